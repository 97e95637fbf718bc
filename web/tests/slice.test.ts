import { describe, expect, it } from "vitest";
import { applyInterp, clipTriangles, planeDistances, sliceTets } from "../src/logic/slice";
import { cubeGrid, signedVolume, soupArea, soupAreaVector } from "./meshes";

// Sections of a linear field are exact on any tet mesh: the tolerances below are f32
// round-off of the interpolated points (1e-5 on unit areas).
const F32 = 1e-5;

function xField(positions: Float64Array, n: number): Float32Array {
  return Float32Array.from({ length: n }, (_, i) => positions[3 * i]);
}

describe("sliceTets", () => {
  it("cuts the unit cube in a unit square for every level", () => {
    const m = cubeGrid(3);
    const s = xField(m.positions, m.n);
    for (const level of [0.1, 1 / 3, 0.5, 0.77]) {
      const ip = sliceTets(m.tets, s, level);
      const out = new Float32Array(3 * ip.count);
      applyInterp(ip, m.positions, out);
      expect(ip.count % 3).toBe(0);
      expect(soupArea(out, ip.count)).toBeCloseTo(1, 5);
      for (let i = 0; i < ip.count; i++) expect(Math.abs(out[3 * i] - level)).toBeLessThan(F32);
    }
  });

  it("is empty outside the mesh and skips the tets keep() refuses", () => {
    const m = cubeGrid(2);
    const s = xField(m.positions, m.n);
    expect(sliceTets(m.tets, s, 1.5).count).toBe(0);
    expect(sliceTets(m.tets, s, 0.3, () => false).count).toBe(0);
  });

  it("cuts an oblique plane through the cube centre in a regular hexagon", () => {
    const m = cubeGrid(4);
    const n = [1, 1, 1].map((v) => v / Math.sqrt(3));
    const s = planeDistances(m.positions, n, n[0] * 1.5, new Float32Array(m.n));
    const ip = sliceTets(m.tets, s, 0);
    const out = new Float32Array(3 * ip.count);
    applyInterp(ip, m.positions, out);
    // The hexagon through the midpoints of six edges of the unit cube: area 3√3/4.
    expect(soupArea(out, ip.count)).toBeCloseTo((3 * Math.sqrt(3)) / 4, 4);
  });
});

describe("clipTriangles", () => {
  it("keeps the part of the boundary at or above the level, outward", () => {
    const m = cubeGrid(3);
    const s = xField(m.positions, m.n);
    const ip = clipTriangles(m.boundary, s, 0.3);
    const out = new Float32Array(3 * ip.count);
    applyInterp(ip, m.positions, out);
    // Face x = 1 plus four side strips 0.7 wide.
    expect(soupArea(out, ip.count)).toBeCloseTo(1 + 4 * 0.7, 4);
    // Orientation kept: a closed outward surface has zero area vector, so the open box must
    // sum to minus its missing outward lid at x = 0.3, i.e. −(−1, 0, 0) = (1, 0, 0).
    const a = soupAreaVector(out, ip.count);
    expect(a[0]).toBeCloseTo(1, 4);
    expect(a[1]).toBeCloseTo(0, 4);
    expect(a[2]).toBeCloseTo(0, 4);
  });

  it("keeps everything at a level below the field and nothing above it", () => {
    const m = cubeGrid(2);
    const s = xField(m.positions, m.n);
    expect(clipTriangles(m.boundary, s, -1).count).toBe(m.boundary.length);
    expect(clipTriangles(m.boundary, s, 2).count).toBe(0);
  });
});

describe("test meshes", () => {
  it("are positively oriented and fill the cube", () => {
    const m = cubeGrid(2);
    let v = 0;
    for (let t = 0; t < m.tets.length; t += 4) {
      const vt = signedVolume(m.positions, m.tets[t], m.tets[t + 1], m.tets[t + 2], m.tets[t + 3]);
      expect(vt).toBeGreaterThan(0);
      v += vt;
    }
    expect(v).toBeCloseTo(1, 12); // f64 sum of 48 tets
  });
});
