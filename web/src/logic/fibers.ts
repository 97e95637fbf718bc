// Fibre directions in the deformed heart: each vertex's fibre mapped by the least-squares
// deformation gradient of its 1-ring, F = (Σ d_j D_jᵀ)(Σ D_j D_jᵀ)⁻¹ with D_j, d_j the rest
// and current neighbour offsets. F f = Σ d_j (D_j · g) with g = (Σ D_j D_jᵀ)⁻¹ f, so the
// weights D_j · g are precomputed and a frame costs one axpy per neighbour.

export interface FibreMap {
  weights: Float64Array; // one per CSR entry
  offsets: Uint32Array;
  indices: Uint32Array;
}

/** m⁻¹ f for a symmetric 3×3 m (row-major); null when m is singular to round-off. */
function solve3(m: number[], f: number[]): number[] | null {
  const [a, b, c, d, e, k, g, h, i] = m;
  const det = a * (e * i - k * h) - b * (d * i - k * g) + c * (d * h - e * g);
  // 1e-12 relative to the cube of the trace: singular up to round-off.
  if (!(Math.abs(det) > 1e-12 * Math.pow(Math.abs(a) + Math.abs(e) + Math.abs(i), 3))) return null;
  const inv = [e * i - k * h, c * h - b * i, b * k - c * e, k * g - d * i, a * i - c * g,
    c * d - a * k, d * h - e * g, b * g - a * h, a * e - b * d];
  return [0, 1, 2].map((r) => (inv[3 * r] * f[0] + inv[3 * r + 1] * f[1] + inv[3 * r + 2] * f[2]) / det);
}

export function fibreMap(rest: ArrayLike<number>, fibres: ArrayLike<number>, offsets: Uint32Array,
                         indices: Uint32Array): FibreMap {
  const n = offsets.length - 1;
  const weights = new Float64Array(indices.length);
  const offset = (r: number, j: number, p: number) => rest[3 * j + p] - rest[3 * r + p];
  for (let r = 0; r < n; r++) {
    const m = [0, 0, 0, 0, 0, 0, 0, 0, 0];
    for (let k = offsets[r]; k < offsets[r + 1]; k++) {
      for (let p = 0; p < 3; p++) {
        for (let q = 0; q < 3; q++) m[3 * p + q] += offset(r, indices[k], p) * offset(r, indices[k], q);
      }
    }
    const g = solve3(m, [fibres[3 * r], fibres[3 * r + 1], fibres[3 * r + 2]]);
    if (!g) continue; // a flat ring (never in a tet mesh): weights 0, no fibre drawn
    for (let k = offsets[r]; k < offsets[r + 1]; k++) {
      const j = indices[k];
      weights[k] = offset(r, j, 0) * g[0] + offset(r, j, 1) * g[1] + offset(r, j, 2) * g[2];
    }
  }
  return { weights, offsets, indices };
}

/** Unit deformed fibre of vertex r into out[0..2]; false when it has none. */
export function deformedFibre(map: FibreMap, x: ArrayLike<number>, r: number, out: number[]): boolean {
  let fx = 0;
  let fy = 0;
  let fz = 0;
  for (let k = map.offsets[r]; k < map.offsets[r + 1]; k++) {
    const j = map.indices[k];
    const w = map.weights[k];
    fx += (x[3 * j] - x[3 * r]) * w;
    fy += (x[3 * j + 1] - x[3 * r + 1]) * w;
    fz += (x[3 * j + 2] - x[3 * r + 2]) * w;
  }
  const len = Math.hypot(fx, fy, fz);
  if (!(len > 0)) return false;
  out[0] = fx / len;
  out[1] = fy / len;
  out[2] = fz / len;
  return true;
}
