import { describe, expect, it } from "vitest";
import { checksum, edgeLengths, meanPairDistance, neighbours, shapeChange, tetEdges, vertexStrain } from "../src/logic/mesh";
import { deformedFibre, fibreMap } from "../src/logic/fibers";
import { cubeGrid } from "./meshes";

describe("connectivity", () => {
  it("a Kuhn cube has 19 edges: 12 sides, 6 face and 1 body diagonal", () => {
    const m = cubeGrid(1);
    expect(tetEdges(m.tets, m.n).length / 2).toBe(19);
  });

  it("neighbours are symmetric and count each edge twice", () => {
    const m = cubeGrid(2);
    const edges = tetEdges(m.tets, m.n);
    const { offsets, indices } = neighbours(edges, m.n);
    expect(offsets[m.n]).toBe(edges.length);
    for (let i = 0; i < m.n; i++) {
      for (let k = offsets[i]; k < offsets[i + 1]; k++) {
        const j = indices[k];
        expect(Array.from(indices.slice(offsets[j], offsets[j + 1]))).toContain(i);
      }
    }
  });
});

describe("measures", () => {
  it("strain of a uniform stretch by 10 % is 0.1 at every vertex", () => {
    const m = cubeGrid(2);
    const edges = tetEdges(m.tets, m.n);
    const rest = edgeLengths(m.positions, edges);
    const x = m.positions.map((v) => 1.1 * v);
    const strain = vertexStrain(x, edges, rest, new Float32Array(m.n));
    for (const s of strain) expect(s).toBeCloseTo(0.1, 6); // f32 storage
  });

  it("wall thickness is the mean pair distance", () => {
    const x = new Float64Array([0, 0, 0, 3, 4, 0, 0, 0, 1, 0, 0, 2]);
    expect(meanPairDistance(x, new Uint32Array([0, 1, 2, 3]))).toBeCloseTo((5 + 1) / 2, 12);
  });

  it("the checksum sees a single moved coordinate", () => {
    const x = new Float64Array(30).map((_, i) => i * 0.5);
    const y = x.slice();
    y[17] += 1e-3;
    expect(checksum(x)).not.toBe(checksum(y));
  });
});

describe("deformed fibres", () => {
  const m = cubeGrid(2);
  const { offsets, indices } = neighbours(tetEdges(m.tets, m.n), m.n);
  const f0 = [0.6, 0, 0.8];
  const fibres = new Float64Array(3 * m.n).map((_, i) => f0[i % 3]);
  const map = fibreMap(m.positions, fibres, offsets, indices);

  function mapped(F: number[]): Float64Array {
    return m.positions.map((_, i) => {
      const r = Math.floor(i / 3);
      const c = i % 3;
      const p = [m.positions[3 * r], m.positions[3 * r + 1], m.positions[3 * r + 2]];
      return F[3 * c] * p[0] + F[3 * c + 1] * p[1] + F[3 * c + 2] * p[2] + 7 * c; // + a shift
    });
  }

  it("follow an affine map exactly: F f / |F f| (the least squares fit is exact)", () => {
    const F = [1.2, 0.3, 0, -0.1, 0.9, 0.2, 0.05, 0, 0.7];
    const x = mapped(F);
    const ff = [0, 1, 2].map((r) => F[3 * r] * f0[0] + F[3 * r + 1] * f0[1] + F[3 * r + 2] * f0[2]);
    const len = Math.hypot(...ff);
    const out = [0, 0, 0];
    for (let r = 0; r < m.n; r++) {
      expect(deformedFibre(map, x, r, out)).toBe(true);
      for (let c = 0; c < 3; c++) expect(out[c]).toBeCloseTo(ff[c] / len, 10); // f64 solve
    }
  });

  it("turn with a rigid rotation", () => {
    const a = 0.7;
    const R = [Math.cos(a), -Math.sin(a), 0, Math.sin(a), Math.cos(a), 0, 0, 0, 1];
    const x = mapped(R);
    const out = [0, 0, 0];
    deformedFibre(map, x, 4, out);
    expect(out[0]).toBeCloseTo(Math.cos(a) * 0.6, 10);
    expect(out[1]).toBeCloseTo(Math.sin(a) * 0.6, 10);
    expect(out[2]).toBeCloseTo(0.8, 10);
  });
});

describe("shapeChange", () => {
  it("is zero for a rigid motion and the mean distance change otherwise", () => {
    const m = cubeGrid(1);
    const a = 0.4;
    const moved = m.positions.map((_, i) => {
      const r = Math.floor(i / 3);
      const [x, y, z] = [m.positions[3 * r], m.positions[3 * r + 1], m.positions[3 * r + 2]];
      return [Math.cos(a) * x - Math.sin(a) * y + 3, Math.sin(a) * x + Math.cos(a) * y - 1, z + 2][i % 3];
    });
    expect(shapeChange(m.positions, moved, 5)).toBeLessThan(1e-12); // f64 round-off
    const scaled = m.positions.map((v) => 2 * v);
    // Doubling every distance from vertex 0 (at the origin) adds each distance once.
    let mean = 0;
    for (let i = 0; i < m.n; i++) mean += Math.hypot(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]) / m.n;
    expect(shapeChange(m.positions, scaled, 0)).toBeCloseTo(mean, 12);
  });
});
