import { describe, expect, it } from "vitest";
import { cross, dot, flip, planeFromStroke, Vec3 } from "../src/logic/plane";
import { pullForces, rayPlane } from "../src/logic/drag";

describe("planeFromStroke", () => {
  it("contains both stroke ends and the view direction", () => {
    const p0: Vec3 = [1, 2, 3];
    const p1: Vec3 = [4, -1, 2];
    const dir: Vec3 = [0.2, 0.3, -1];
    const plane = planeFromStroke(p0, p1, dir)!;
    expect(Math.hypot(...plane.normal)).toBeCloseTo(1, 12); // unit to f64 round-off
    for (const p of [p0, p1, [p0[0] + 5 * dir[0], p0[1] + 5 * dir[1], p0[2] + 5 * dir[2]] as Vec3]) {
      expect(dot(plane.normal, p) - plane.d).toBeCloseTo(0, 12);
    }
  });

  it("through the eye: the plane holds the eye when dir points from it to p0", () => {
    const eye: Vec3 = [0, 0, 10];
    const p0: Vec3 = [-1, 0.5, 9];
    const p1: Vec3 = [1, -0.5, 9];
    const plane = planeFromStroke(p0, p1, [p0[0] - eye[0], p0[1] - eye[1], p0[2] - eye[2]])!;
    expect(dot(plane.normal, eye) - plane.d).toBeCloseTo(0, 12);
  });

  it("refuses a stroke of no length or along the view", () => {
    expect(planeFromStroke([1, 1, 1], [1, 1, 1], [0, 0, -1])).toBeNull();
    expect(planeFromStroke([0, 0, 0], [0, 0, -2], [0, 0, -1])).toBeNull();
  });

  it("a horizontal stroke seen along −z keeps one half, flip the other", () => {
    const plane = planeFromStroke([-1, 0, 0], [1, 0, 0], [0, 0, -1])!;
    expect(plane.normal).toEqual(cross([2, 0, 0], [0, 0, -1]).map((v) => v / 2));
    const back = flip(plane);
    expect(dot(back.normal, [0, 1, 0]) - back.d).toBeLessThan(0);
    expect(dot(plane.normal, [0, 1, 0]) - plane.d).toBeGreaterThan(0);
  });
});

describe("pullForces", () => {
  const masses = [0.5, 0.1, 0.2];
  it("is proportional to the pull and to each vertex's mass over dt²", () => {
    const f1 = pullForces(0, [1, 2], [0, 0, 0], [1, 2, 0], masses, 0.01, 0.3, 100);
    const f2 = pullForces(0, [1, 2], [0, 0, 0], [2, 4, 0], masses, 0.01, 0.3, 100);
    expect(f1.map((f) => f.vertex)).toEqual([0, 1, 2]);
    for (let i = 0; i < 3; i++) {
      const k = (0.3 * masses[i]) / 1e-4;
      expect(f1[i].force[0]).toBeCloseTo(k * 1, 9);
      expect(f1[i].force[1]).toBeCloseTo(k * 2, 9);
      expect(f2[i].force[1]).toBeCloseTo(2 * f1[i].force[1], 9);
    }
  });

  it("caps the pull at maxPull", () => {
    const [f] = pullForces(0, [], [0, 0, 0], [30, 40, 0], masses, 0.01, 1, 5);
    const k = masses[0] / 1e-4;
    expect(Math.hypot(...f.force)).toBeCloseTo(5 * k, 6);
    expect(f.force[0] / f.force[1]).toBeCloseTo(0.75, 12);
  });

  it("no pull, no force", () => {
    const [f] = pullForces(0, [], [1, 2, 3], [1, 2, 3], masses, 0.01, 1, 5);
    expect(f.force).toEqual([0, 0, 0]);
  });
});

describe("rayPlane", () => {
  it("meets the plane where the line does, or never when parallel", () => {
    expect(rayPlane([0, 0, 10], [0, 0, -1], [5, 5, 2], [0, 0, 1])).toEqual([0, 0, 2]);
    expect(rayPlane([0, 0, 10], [1, 0, 0], [5, 5, 2], [0, 0, 1])).toBeNull();
  });
});
