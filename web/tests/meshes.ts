// Small tet meshes for the tests: a k×k×k grid of unit-size cubes, each split into the six
// Kuhn tets (along the three axis permutations), positively oriented, with its boundary.

export interface TestMesh {
  positions: Float64Array;
  tets: Uint32Array;
  boundary: Uint32Array; // outward
  n: number;
}

const PERMS = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];

export function signedVolume(x: ArrayLike<number>, a: number, b: number, c: number, d: number): number {
  const u = [0, 1, 2].map((k) => x[3 * b + k] - x[3 * a + k]);
  const v = [0, 1, 2].map((k) => x[3 * c + k] - x[3 * a + k]);
  const w = [0, 1, 2].map((k) => x[3 * d + k] - x[3 * a + k]);
  return (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) +
    u[2] * (v[0] * w[1] - v[1] * w[0])) / 6;
}

export function cubeGrid(k: number, size = 1): TestMesh {
  const m = k + 1;
  const id = (i: number, j: number, l: number) => i + m * (j + m * l);
  const positions = new Float64Array(3 * m * m * m);
  for (let l = 0; l < m; l++) for (let j = 0; j < m; j++) for (let i = 0; i < m; i++) {
    positions.set([(i * size) / k, (j * size) / k, (l * size) / k], 3 * id(i, j, l));
  }
  const tets: number[] = [];
  for (let l = 0; l < k; l++) for (let j = 0; j < k; j++) for (let i = 0; i < k; i++) {
    for (const perm of PERMS) {
      const c = [i, j, l];
      const path = [id(c[0], c[1], c[2])];
      for (const axis of perm) {
        c[axis]++;
        path.push(id(c[0], c[1], c[2]));
      }
      if (signedVolume(positions, path[0], path[1], path[2], path[3]) < 0) [path[2], path[3]] = [path[3], path[2]];
      tets.push(...path);
    }
  }
  return { positions, tets: new Uint32Array(tets), boundary: boundaryOf(tets), n: m * m * m };
}

function boundaryOf(tets: number[]): Uint32Array {
  const faces = new Map<string, { tri: number[]; count: number }>();
  for (let t = 0; t < tets.length; t += 4) {
    const v = tets.slice(t, t + 4);
    // Faces of a positive tet (a,b,c,d) seen from outside: (b,c,d), (a,d,c), (a,b,d), (a,c,b).
    for (const tri of [[v[1], v[2], v[3]], [v[0], v[3], v[2]], [v[0], v[1], v[3]], [v[0], v[2], v[1]]]) {
      const key = [...tri].sort((p, q) => p - q).join(",");
      const f = faces.get(key);
      if (f) f.count++;
      else faces.set(key, { tri, count: 1 });
    }
  }
  return new Uint32Array([...faces.values()].filter((f) => f.count === 1).flatMap((f) => f.tri));
}

/** Area vector (½ Σ (b−a)×(c−a)) of a triangle soup given as points. */
export function soupAreaVector(p: Float32Array, count: number): [number, number, number] {
  const s: [number, number, number] = [0, 0, 0];
  for (let i = 0; i < count; i += 3) {
    const u = [0, 1, 2].map((k) => p[3 * (i + 1) + k] - p[3 * i + k]);
    const v = [0, 1, 2].map((k) => p[3 * (i + 2) + k] - p[3 * i + k]);
    s[0] += (u[1] * v[2] - u[2] * v[1]) / 2;
    s[1] += (u[2] * v[0] - u[0] * v[2]) / 2;
    s[2] += (u[0] * v[1] - u[1] * v[0]) / 2;
  }
  return s;
}

/** Total (unsigned) area of a triangle soup. */
export function soupArea(p: Float32Array, count: number): number {
  let s = 0;
  for (let i = 0; i < count; i += 3) {
    const u = [0, 1, 2].map((k) => p[3 * (i + 1) + k] - p[3 * i + k]);
    const v = [0, 1, 2].map((k) => p[3 * (i + 2) + k] - p[3 * i + k]);
    s += Math.hypot(u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]) / 2;
  }
  return s;
}
