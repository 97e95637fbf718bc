import { describe, expect, it } from "vitest";
import { LABEL_COLOURS, labelColours, rampColours, range } from "../src/logic/colors";

describe("colours", () => {
  it("ramp: blue at lo, white mid-way, red at hi, clamped outside", () => {
    const out = rampColours([0, 5, 10, -3, 40], 0, 10, new Float32Array(15));
    expect(Array.from(out.slice(0, 3))).toEqual([0.2, 0.3, 1].map(Math.fround));
    expect(Array.from(out.slice(3, 6))).toEqual([1, 1, 1]);
    expect(Array.from(out.slice(6, 9)).map((v) => +v.toFixed(6))).toEqual([1, 0.2, 0.2]);
    expect(Array.from(out.slice(9, 12))).toEqual(Array.from(out.slice(0, 3)));
    expect(Array.from(out.slice(12, 15))).toEqual(Array.from(out.slice(6, 9)));
  });

  it("labels take their chamber colour, unknown labels grey", () => {
    const out = labelColours([1, 2, 99], new Float32Array(9));
    expect(Array.from(out.slice(0, 3))).toEqual(LABEL_COLOURS[1].map(Math.fround));
    expect(Array.from(out.slice(3, 6))).toEqual(LABEL_COLOURS[2].map(Math.fround));
    expect(Array.from(out.slice(6, 9))).toEqual([0.8, 0.8, 0.8].map(Math.fround));
    expect(range([3, -1, 7])).toEqual([-1, 7]);
  });
});
