// The model behind a label's time-contraction curve editor: control points (phase, value)
// dragged within their neighbours' phases and the value range [0, 1].

import type { CurveSpec, CurveKind } from "../model/format";

/** Smallest phase gap kept between neighbouring control points (PCHIP needs distinct knots). */
export const MIN_GAP = 0.005;

export class CurveEditor {
  phases: number[];
  values: number[];
  kind: CurveKind;

  constructor(spec: CurveSpec) {
    this.phases = [...spec.phases];
    this.values = [...spec.values];
    this.kind = spec.kind;
  }

  spec(): CurveSpec {
    return { kind: this.kind, phases: [...this.phases], values: [...this.values] };
  }

  /** Index of the control point within radius of (phase, value) in unit coords, or -1. */
  hit(phase: number, value: number, radius: number): number {
    let best = -1;
    let bestD = radius;
    for (let i = 0; i < this.phases.length; i++) {
      const d = Math.hypot(this.phases[i] - phase, this.values[i] - value);
      if (d <= bestD) {
        best = i;
        bestD = d;
      }
    }
    return best;
  }

  /**
   * Moves point i to (phase, value): the value clamped to [0, 1], the phase kept strictly
   * between its neighbours; the end points keep their phases so the curve spans the cycle.
   */
  move(i: number, phase: number, value: number): void {
    if (i < 0 || i >= this.phases.length) throw new RangeError(`no control point ${i}`);
    this.values[i] = Math.min(1, Math.max(0, value));
    if (i === 0 || i === this.phases.length - 1) return;
    const lo = this.phases[i - 1] + MIN_GAP;
    const hi = this.phases[i + 1] - MIN_GAP;
    this.phases[i] = Math.min(hi, Math.max(lo, phase));
  }
}
