import { describe, expect, it } from "vitest";
import { Clock, phaseOf } from "../src/logic/clock";
import { VolumeTracker } from "../src/logic/volumes";
import { CurveEditor, MIN_GAP } from "../src/logic/curveEditor";

describe("Clock", () => {
  it("runs as many solver frames as real time asks, whatever the frame rate", () => {
    for (const fps of [60, 37, 144]) {
      const c = new Clock(0.01, 100);
      let steps = 0;
      for (let i = 0; i < 3 * fps; i++) steps += c.advance(1000 / fps);
      expect(steps).toBe(300); // 3 s of 10 ms frames: exact, the debt carries the remainders
    }
  });

  it("scales with speed, stops when paused, caps the work of one frame", () => {
    const c = new Clock(0.01, 4);
    c.speed = 0.5;
    expect(c.advance(100)).toBe(4); // 5 owed, capped at 4, the backlog dropped
    expect(c.advance(20)).toBe(1);
    c.toggle();
    expect(c.advance(1000)).toBe(0);
  });

  it("phase wraps into [0, 1)", () => {
    expect(phaseOf(2.75, 1.1)).toBeCloseTo(0.5, 12);
    expect(phaseOf(-0.275, 1.1)).toBeCloseTo(0.75, 12);
  });
});

describe("VolumeTracker", () => {
  const T = 1.1;
  const dt = 0.01;
  // V(t) = 100 − 40 sin²(πt/T): EDV 100 at t = 0, ESV 60 mid-cycle; EF = 0.4.
  const volume = (t: number) => 100 - 40 * Math.sin((Math.PI * t) / T) ** 2;

  it("gives the EF of the last complete cycle only", () => {
    const tr = new VolumeTracker(T);
    for (let k = 0; k <= 100; k++) tr.add(k * dt, volume(k * dt));
    expect(tr.summary).toBeNull(); // the first cycle is still running
    for (let k = 101; k <= 112; k++) tr.add(k * dt, volume(k * dt));
    // Sampled every 10 ms the minimum lies within (π·0.01/1.1)² · 40 ≈ 3e-3 of 60.
    expect(tr.summary!.ef).toBeCloseTo(0.4, 3);
    expect(tr.summary!.edv).toBeCloseTo(100, 6);
    expect(tr.last.length).toBe(110);
  });

  it("a cycle joined mid-way or broken by scrubbing back gives no summary", () => {
    const tr = new VolumeTracker(T);
    for (let k = 50; k <= 120; k++) tr.add(k * dt, volume(k * dt)); // starts mid-cycle
    expect(tr.summary).toBeNull();
    for (let k = 121; k <= 180; k++) tr.add(k * dt, volume(k * dt));
    tr.add(0.5, volume(0.5)); // scrubbed back
    for (let k = 51; k <= 115; k++) tr.add(k * dt, volume(k * dt));
    expect(tr.summary).toBeNull();
  });
});

describe("CurveEditor", () => {
  const spec = { kind: "smooth" as const, phases: [0, 0.3, 0.6, 1], values: [0, 1, 0.5, 0] };

  it("keeps a dragged point between its neighbours and in [0, 1]", () => {
    const e = new CurveEditor(spec);
    e.move(1, 0.9, 1.4);
    expect(e.phases[1]).toBeCloseTo(0.6 - MIN_GAP, 12);
    expect(e.values[1]).toBe(1);
    e.move(2, -1, -0.2);
    expect(e.phases[2]).toBeCloseTo(e.phases[1] + MIN_GAP, 12);
    expect(e.values[2]).toBe(0);
  });

  it("end points keep their phases; the spec is a copy", () => {
    const e = new CurveEditor(spec);
    e.move(0, 0.2, 0.3);
    expect(e.phases[0]).toBe(0);
    expect(e.values[0]).toBeCloseTo(0.3, 12);
    const s = e.spec();
    s.values[0] = 9;
    expect(e.values[0]).toBeCloseTo(0.3, 12);
    expect(spec.values[0]).toBe(0);
  });

  it("hits the nearest point within the radius", () => {
    const e = new CurveEditor(spec);
    expect(e.hit(0.31, 0.98, 0.05)).toBe(1);
    expect(e.hit(0.45, 0.2, 0.05)).toBe(-1);
  });
});
