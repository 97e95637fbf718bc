// Time control: how many solver frames to run for the wall-clock time that passed, so the
// heart beats in real time (scaled by speed) whatever the display's frame rate.

export class Clock {
  playing = true;
  speed = 1;
  private debt = 0; // simulated seconds owed but not yet stepped

  /** dt: the solver's frame, s; maxSteps bounds the work of one display frame. */
  constructor(public dt: number, public maxSteps = 4) {
    if (!(dt > 0)) throw new RangeError(`dt must be > 0, got ${dt}`);
  }

  /** Steps to run now for elapsedMs of wall-clock time since the last display frame. */
  advance(elapsedMs: number): number {
    if (!this.playing || !(elapsedMs > 0)) return 0;
    this.debt += (elapsedMs / 1000) * this.speed;
    const steps = Math.floor(this.debt / this.dt + 1e-9); // 1e-9: round-off of the sum
    if (steps > this.maxSteps) {
      this.debt = 0; // too slow to keep up: drop the backlog rather than spiral
      return this.maxSteps;
    }
    this.debt -= steps * this.dt;
    return steps;
  }

  toggle(): void {
    this.playing = !this.playing;
    this.debt = 0;
  }
}

/** Phase in [0, 1) of time t in a cycle of length cycle. */
export function phaseOf(t: number, cycle: number): number {
  const p = (t % cycle) / cycle;
  return p < 0 ? p + 1 : p;
}
