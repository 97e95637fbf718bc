// Mesh connectivity and per-frame measures computed on the page.

/** The unique edges (i < j) of the tets, as pairs. */
export function tetEdges(tets: Uint32Array, n: number): Uint32Array {
  const seen = new Set<number>();
  const out: number[] = [];
  const pairs = [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]];
  for (let t = 0; t < tets.length; t += 4) {
    for (const [p, q] of pairs) {
      const a = Math.min(tets[t + p], tets[t + q]);
      const b = Math.max(tets[t + p], tets[t + q]);
      const key = a * n + b; // exact below 2^53, i.e. for any n < 9e7
      if (!seen.has(key)) {
        seen.add(key);
        out.push(a, b);
      }
    }
  }
  return new Uint32Array(out);
}

/** 1-ring neighbours of every vertex as CSR (offsets n+1, indices). */
export function neighbours(edges: Uint32Array, n: number): { offsets: Uint32Array; indices: Uint32Array } {
  const offsets = new Uint32Array(n + 1);
  for (let e = 0; e < edges.length; e++) offsets[edges[e] + 1]++;
  for (let i = 0; i < n; i++) offsets[i + 1] += offsets[i];
  const fill = offsets.slice(0, n);
  const indices = new Uint32Array(edges.length);
  for (let e = 0; e < edges.length; e += 2) {
    const a = edges[e];
    const b = edges[e + 1];
    indices[fill[a]++] = b;
    indices[fill[b]++] = a;
  }
  return { offsets, indices };
}

function dist(p: ArrayLike<number>, i: number, j: number): number {
  return Math.hypot(p[3 * i] - p[3 * j], p[3 * i + 1] - p[3 * j + 1], p[3 * i + 2] - p[3 * j + 2]);
}

/** Wall thickness: the mean distance of the (endocardial, epicardial) vertex pairs. */
export function meanPairDistance(positions: ArrayLike<number>, pairs: Uint32Array): number {
  let sum = 0;
  for (let p = 0; p < pairs.length; p += 2) sum += dist(positions, pairs[p], pairs[p + 1]);
  return pairs.length ? sum / (pairs.length / 2) : NaN;
}

/** Rest length of every edge. */
export function edgeLengths(positions: ArrayLike<number>, edges: Uint32Array): Float64Array {
  const out = new Float64Array(edges.length / 2);
  for (let e = 0; e < out.length; e++) out[e] = dist(positions, edges[2 * e], edges[2 * e + 1]);
  return out;
}

/** Per-vertex strain: the mean relative length change of the edges at the vertex. */
export function vertexStrain(positions: ArrayLike<number>, edges: Uint32Array, rest: Float64Array,
                             out: Float32Array): Float32Array {
  const count = new Uint16Array(out.length);
  out.fill(0);
  for (let e = 0; e < rest.length; e++) {
    const a = edges[2 * e];
    const b = edges[2 * e + 1];
    const strain = dist(positions, a, b) / rest[e] - 1;
    out[a] += strain;
    out[b] += strain;
    count[a]++;
    count[b]++;
  }
  for (let i = 0; i < out.length; i++) if (count[i]) out[i] /= count[i];
  return out;
}

/** A cheap fingerprint of the positions, for tests to see that the shape changed. */
export function checksum(positions: ArrayLike<number>): number {
  let s = 0;
  for (let i = 0; i < positions.length; i++) s += positions[i] * ((i % 7) + 1);
  return s;
}

/**
 * How much the shape around vertex v differs from the rest shape, whatever the rigid motion:
 * the mean change of the distances from v to every vertex, mm.
 */
export function shapeChange(rest: ArrayLike<number>, x: ArrayLike<number>, v: number): number {
  const n = x.length / 3;
  let sum = 0;
  for (let i = 0; i < n; i++) sum += Math.abs(dist(x, i, v) - dist(rest, i, v));
  return sum / n;
}

/** The centre of the bounding box of x (3n) and half its diagonal. */
export function bounds(x: ArrayLike<number>): [[number, number, number], number] {
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < x.length; i += 3) {
    for (let c = 0; c < 3; c++) {
      lo[c] = Math.min(lo[c], x[i + c]);
      hi[c] = Math.max(hi[c], x[i + c]);
    }
  }
  const centre: [number, number, number] = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
  return [centre, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2];
}
