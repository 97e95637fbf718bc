// Vertex colours for the views: by label, or a scalar mapped through a blue-white-red ramp.

export const LABEL_COLOURS: Record<number, [number, number, number]> = {
  1: [0.84, 0.25, 0.25], // LV
  2: [0.27, 0.45, 0.83], // RV
  3: [0.62, 0.36, 0.75], // septum
  4: [0.93, 0.6, 0.3], // LA
  5: [0.35, 0.72, 0.62], // RA
  6: [0.6, 0.6, 0.6], // excluded
};

export function labelColours(labels: ArrayLike<number>, out: Float32Array): Float32Array {
  for (let i = 0; i < labels.length; i++) {
    const c = LABEL_COLOURS[labels[i]] ?? [0.8, 0.8, 0.8];
    out[3 * i] = c[0];
    out[3 * i + 1] = c[1];
    out[3 * i + 2] = c[2];
  }
  return out;
}

/** Blue (lo) → white → red (hi); values outside the range are clamped. */
export function rampColours(values: ArrayLike<number>, lo: number, hi: number,
                            out: Float32Array): Float32Array {
  const span = hi > lo ? hi - lo : 1;
  for (let i = 0; i < values.length; i++) {
    const x = Math.min(1, Math.max(0, (values[i] - lo) / span));
    const r = x < 0.5 ? 0.2 + 1.6 * x : 1;
    const g = x < 0.5 ? 0.3 + 1.4 * x : 1 - 1.6 * (x - 0.5);
    const b = x < 0.5 ? 1 : 1 - 1.6 * (x - 0.5);
    out[3 * i] = r;
    out[3 * i + 1] = g;
    out[3 * i + 2] = b;
  }
  return out;
}

export function range(values: ArrayLike<number>): [number, number] {
  let lo = Infinity;
  let hi = -Infinity;
  for (let i = 0; i < values.length; i++) {
    lo = Math.min(lo, values[i]);
    hi = Math.max(hi, values[i]);
  }
  return [lo, hi];
}
