// Writes a test mesh in the browser model format (docs/web.md), as the Python side does.

import type { TestMesh } from "./meshes";

type Typed = Float64Array | Float32Array | Uint32Array | Uint8Array;

const DTYPE = (a: Typed) => a instanceof Float64Array ? "float64" : a instanceof Float32Array ? "float32"
  : a instanceof Uint32Array ? "uint32" : "uint8";

export function pack(arrays: Record<string, [Typed, number[]]>): { table: Record<string, unknown>; bin: ArrayBuffer } {
  const table: Record<string, unknown> = {};
  let offset = 0;
  for (const [name, [a, shape]] of Object.entries(arrays)) {
    table[name] = { dtype: DTYPE(a), shape, offset };
    offset += Math.ceil(a.byteLength / 8) * 8;
  }
  const bin = new ArrayBuffer(offset);
  for (const [name, [a]] of Object.entries(arrays)) {
    const at = (table[name] as { offset: number }).offset;
    new Uint8Array(bin, at, a.byteLength).set(new Uint8Array(a.buffer, a.byteOffset, a.byteLength));
  }
  return { table, bin };
}

export function modelFiles(m: TestMesh, extra: Record<string, [Typed, number[]]> = {}) {
  const nt = m.tets.length / 4;
  const size = Math.max(...m.positions.filter((_, i) => i % 3 === 0)); // depth = x / size
  const { table, bin } = pack({
    positions: [m.positions, [m.n, 3]],
    tets: [m.tets, [nt, 4]],
    masses: [new Float64Array(m.n).fill(0.01), [m.n]],
    fibers: [new Float64Array(3 * m.n).map((_, i) => (i % 3 === 0 ? 1 : 0)), [m.n, 3]],
    labels: [new Uint8Array(m.n).fill(1), [m.n]],
    cell_labels: [new Uint8Array(nt).fill(1), [nt]],
    boundary: [m.boundary, [m.boundary.length / 3, 3]],
    delay: [new Float64Array(m.n), [m.n]],
    activation: [new Float32Array(m.n), [m.n]],
    depth: [Float32Array.from({ length: m.n }, (_, i) => m.positions[3 * i] / size), [m.n]],
    ...extra,
  });
  const meta = {
    format: "cardiokin-web-model", version: 1, name: "cube", vertices: m.n, tets: nt,
    units: { length: "mm", time: "s", mass: "g" },
    label_names: { "1": "LV" }, axis: [0, 0, 1], arrays: table, chambers: {},
    timing: { cycle_s: 1, default_curve: { kind: "linear", phases: [0, 0.5, 1], values: [0, 1, 0] },
      curves: {}, excluded_labels: [] },
    solver: { max_contraction: 0.3, stiffness_iterations: 5, dt_s: 0.01, damping: 1, weights: "anisotropic",
      volume_preservation: true },
  };
  return { meta, bin };
}
