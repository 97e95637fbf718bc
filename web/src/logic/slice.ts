// Level sets of a per-vertex scalar field on the mesh, as lists of interpolated points:
// the cross-section of the tets where s = level (the cut's cap, the peeled layer's face)
// and the part of the boundary triangles where s >= level. Every three consecutive points
// form a triangle; a point is vertex a moved towards vertex b by the fraction w, so the
// same topology can follow the beating heart by re-interpolating the current positions.

export interface Interp {
  a: Uint32Array;
  b: Uint32Array;
  w: Float32Array;
  count: number; // points in use (a multiple of 3)
}

class InterpBuilder {
  private a: Uint32Array;
  private b: Uint32Array;
  private w: Float32Array;
  count = 0;

  constructor(capacity: number) {
    const c = Math.max(48, capacity);
    this.a = new Uint32Array(c);
    this.b = new Uint32Array(c);
    this.w = new Float32Array(c);
  }

  private grow(): void {
    const c = this.a.length * 2;
    const a = new Uint32Array(c);
    const b = new Uint32Array(c);
    const w = new Float32Array(c);
    a.set(this.a);
    b.set(this.b);
    w.set(this.w);
    this.a = a;
    this.b = b;
    this.w = w;
  }

  vertex(i: number): void {
    this.edge(i, i, 0);
  }

  edge(i: number, j: number, w: number): void {
    if (this.count === this.a.length) this.grow();
    this.a[this.count] = i;
    this.b[this.count] = j;
    this.w[this.count] = w;
    this.count++;
  }

  /** The point on edge (i, j) where the field crosses level. */
  crossing(i: number, j: number, s: ArrayLike<number>, level: number): void {
    const d = s[j] - s[i];
    this.edge(i, j, d === 0 ? 0.5 : (level - s[i]) / d);
  }

  build(): Interp {
    return { a: this.a, b: this.b, w: this.w, count: this.count };
  }
}

/**
 * The surface s = level inside the tets (4 vertex ids each): one triangle where one or
 * three corners are at or above level, two where two are. keep(t) may skip tet t.
 */
export function sliceTets(tets: Uint32Array, s: ArrayLike<number>, level: number,
                          keep?: (tet: number) => boolean): Interp {
  const out = new InterpBuilder(1024);
  const up: number[] = [0, 0, 0, 0];
  const down: number[] = [0, 0, 0, 0];
  const m = tets.length / 4;
  for (let t = 0; t < m; t++) {
    let nu = 0;
    let nd = 0;
    for (let k = 0; k < 4; k++) {
      const v = tets[4 * t + k];
      if (s[v] >= level) up[nu++] = v;
      else down[nd++] = v;
    }
    if (nu === 0 || nd === 0 || (keep && !keep(t))) continue;
    if (nu === 1 || nd === 1) {
      const apex = nu === 1 ? up[0] : down[0];
      const others = nu === 1 ? down : up;
      for (let k = 0; k < 3; k++) out.crossing(apex, others[k], s, level);
    } else {
      // Quad around the tet: edges u0-d0, u0-d1, u1-d1, u1-d0 follow one another.
      const [u0, u1] = up;
      const [d0, d1] = down;
      out.crossing(u0, d0, s, level);
      out.crossing(u0, d1, s, level);
      out.crossing(u1, d1, s, level);
      out.crossing(u0, d0, s, level);
      out.crossing(u1, d1, s, level);
      out.crossing(u1, d0, s, level);
    }
  }
  return out.build();
}

/** The part of the triangles (3 vertex ids each) where s >= level, orientation kept. */
export function clipTriangles(tris: Uint32Array, s: ArrayLike<number>, level: number): Interp {
  const out = new InterpBuilder(tris.length);
  const k = tris.length / 3;
  for (let f = 0; f < k; f++) {
    const v0 = tris[3 * f];
    const v1 = tris[3 * f + 1];
    const v2 = tris[3 * f + 2];
    const in0 = s[v0] >= level;
    const in1 = s[v1] >= level;
    const in2 = s[v2] >= level;
    const nIn = +in0 + +in1 + +in2;
    if (nIn === 3) {
      out.vertex(v0);
      out.vertex(v1);
      out.vertex(v2);
    } else if (nIn === 1) {
      // Rotate so the inside corner comes first; the rotation keeps the orientation.
      const [a, b, c] = in0 ? [v0, v1, v2] : in1 ? [v1, v2, v0] : [v2, v0, v1];
      out.vertex(a);
      out.crossing(a, b, s, level);
      out.crossing(a, c, s, level);
    } else if (nIn === 2) {
      // Rotate so the outside corner comes last.
      const [a, b, c] = !in2 ? [v0, v1, v2] : !in0 ? [v1, v2, v0] : [v2, v0, v1];
      out.vertex(a);
      out.vertex(b);
      out.crossing(b, c, s, level);
      out.vertex(a);
      out.crossing(b, c, s, level);
      out.crossing(a, c, s, level);
    }
  }
  return out.build();
}

/** Writes the interpolated points of a stride-3 field (positions, colours) into out. */
export function applyInterp(ip: Interp, src: ArrayLike<number>, out: Float32Array): void {
  for (let i = 0; i < ip.count; i++) {
    const a = 3 * ip.a[i];
    const b = 3 * ip.b[i];
    const w = ip.w[i];
    out[3 * i] = src[a] + w * (src[b] - src[a]);
    out[3 * i + 1] = src[a + 1] + w * (src[b + 1] - src[a + 1]);
    out[3 * i + 2] = src[a + 2] + w * (src[b + 2] - src[a + 2]);
  }
}

/** Signed distance of every vertex to the plane n·x = d (n unit). */
export function planeDistances(positions: ArrayLike<number>, normal: readonly number[], d: number,
                               out: Float32Array): Float32Array {
  const n = out.length;
  for (let i = 0; i < n; i++) {
    out[i] = normal[0] * positions[3 * i] + normal[1] * positions[3 * i + 1] +
      normal[2] * positions[3 * i + 2] - d;
  }
  return out;
}
