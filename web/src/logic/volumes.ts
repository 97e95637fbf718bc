// Volume curves and ejection fraction per chamber. EDV and ESV are the largest and smallest
// volume over a cycle (docs/decisions.md: a kinematic model has no valve events).

export interface CycleSummary {
  edv: number;
  esv: number;
  ef: number;
}

export class VolumeTracker {
  /** Samples of the current cycle, [phase, volume] pairs in time order. */
  current: [number, number][] = [];
  /** The last complete cycle's samples (drawn as the reference curve). */
  last: [number, number][] = [];
  summary: CycleSummary | null = null;
  private cycleIndex: number | null = null;
  private lastTime = -Infinity;

  constructor(public cycle: number) {}

  /** Records the volume at time t; a full cycle completes when t enters the next one. */
  add(t: number, volume: number): void {
    if (t < this.lastTime) this.restart(); // scrubbed back: the cycle is no longer whole
    this.lastTime = t;
    const index = Math.floor(t / this.cycle + 1e-9); // 1e-9: t = k·T exactly starts cycle k
    if (this.cycleIndex !== null && index !== this.cycleIndex) {
      if (index === this.cycleIndex + 1 && this.complete()) this.finish();
      else this.current = []; // skipped cycles or a partial cycle: no summary from it
    }
    this.cycleIndex = index;
    this.current.push([t / this.cycle - index, volume]);
  }

  /** Forgets the cycle in progress (parameters changed, time moved). */
  restart(): void {
    this.current = [];
    this.cycleIndex = null;
    this.lastTime = -Infinity;
  }

  /** A cycle counts when it was sampled from its start (a gap of at most 5 % of it). */
  private complete(): boolean {
    return this.current.length >= 3 && this.current[0][0] <= 0.05;
  }

  private finish(): void {
    let edv = -Infinity;
    let esv = Infinity;
    for (const [, v] of this.current) {
      edv = Math.max(edv, v);
      esv = Math.min(esv, v);
    }
    this.summary = { edv, esv, ef: edv > 0 ? (edv - esv) / edv : 0 };
    this.last = this.current;
    this.current = [];
  }
}
