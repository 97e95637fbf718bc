// The wrapper against the real module (web/public/cardiokin.wasm, built by `make` first).
import { readFileSync } from "node:fs";
import { fileURLToPath } from "node:url";
import { beforeAll, describe, expect, it } from "vitest";
import { CardiokinWasm, WasmError } from "../src/wasm/heart";
import { parseModel } from "../src/model/format";
import { cubeGrid, TestMesh } from "./meshes";
import { modelFiles } from "./modelFile";

const WASM = fileURLToPath(new URL("../public/cardiokin.wasm", import.meta.url));
let mod: CardiokinWasm;

beforeAll(async () => {
  mod = await CardiokinWasm.load(readFileSync(WASM));
});

/** The cube's surface turned inwards (a cavity) without its top face, and the top loop. */
function openBox(m: TestMesh): { tris: Uint32Array; loop: Uint32Array } {
  const top = (v: number) => m.positions[3 * v + 2] === 1;
  const tris: number[] = [];
  for (let f = 0; f < m.boundary.length; f += 3) {
    const [a, b, c] = m.boundary.slice(f, f + 3);
    if (!(top(a) && top(b) && top(c))) tris.push(a, c, b);
  }
  // The boundary edges, each used once, followed in the surface's direction.
  const next = new Map<number, number>();
  const edges = new Set<string>();
  for (let f = 0; f < tris.length; f += 3) {
    for (let k = 0; k < 3; k++) edges.add(`${tris[f + k]},${tris[f + ((k + 1) % 3)]}`);
  }
  for (const e of edges) {
    const [a, b] = e.split(",").map(Number);
    if (!edges.has(`${b},${a}`)) next.set(a, b);
  }
  const start = next.keys().next().value as number;
  const loop = [start];
  for (let v = next.get(start)!; v !== start; v = next.get(v)!) loop.push(v);
  return { tris: new Uint32Array(tris), loop: new Uint32Array(loop) };
}

describe("cardiokin.wasm through the wrapper", () => {
  it("evaluates a linear curve exactly and a smooth one through its knots", () => {
    const lin = { kind: "linear" as const, phases: [0, 0.5, 1], values: [0, 1, 0] };
    expect(mod.curveEval(lin, 0.25)).toBeCloseTo(0.5, 12);
    expect(mod.curveEval(lin, 0.8)).toBeCloseTo(0.4, 12);
    const smooth = { kind: "smooth" as const, phases: [0, 0.2, 0.6, 1], values: [0, 0.3, 1, 0] };
    const at = mod.curveEvalMany(smooth, [0.2, 0.6, 0.4]);
    expect(at[0]).toBeCloseTo(0.3, 12);
    expect(at[1]).toBeCloseTo(1, 12);
    // PCHIP keeps monotone data monotone: between knots 0.3 and 1 it stays inside.
    expect(at[2]).toBeGreaterThan(0.3);
    expect(at[2]).toBeLessThan(1);
  });

  it("closes a cavity by a fan over its opening: the open unit box holds 1 mm³", () => {
    const m = cubeGrid(2);
    const { tris, loop } = openBox(m);
    const chamber = mod.prepareChamber(tris, [loop]);
    const ptr = mod.copyIn(m.positions);
    // The lid is planar, so the fan closes the box exactly: f64 round-off.
    expect(mod.cavityVolume(ptr.ptr, chamber)).toBeCloseTo(1, 10);
    mod.free(ptr);
  });

  it("a heart without contraction stays at rest; a force moves it; reset restores it", () => {
    const m = cubeGrid(2);
    const { meta, bin } = modelFiles(m);
    const model = parseModel(meta, bin);
    const heart = mod.newHeart(model, true);
    heart.setPrecision("f64");
    heart.setCurve(255, model.defaultCurve);
    heart.setParams({ maxContraction: 0, iterations: 5, dt: 0.01, damping: 1, cycle: 1, volumePreservation: true });
    for (let i = 0; i < 5; i++) heart.step();
    expect(heart.time()).toBeCloseTo(0.05, 12);
    const x = heart.positions();
    let drift = 0;
    for (let i = 0; i < x.length; i++) drift = Math.max(drift, Math.abs(x[i] - m.positions[i]));
    expect(drift).toBeLessThan(1e-9); // the rest shape is a fixed point, to f64 round-off
    heart.setForce(26, [0, 0, 50]);
    for (let i = 0; i < 5; i++) heart.step();
    expect(heart.positions()[3 * 26 + 2]).toBeGreaterThan(1 + 1e-3);
    heart.reset();
    expect(heart.time()).toBe(0);
    expect(heart.positions()[3 * 26 + 2]).toBe(1);
    heart.dispose();
  });

  it("a heart starts in f32 and follows the f64 heart to f32 round-off", () => {
    const m = cubeGrid(2);
    const { meta, bin } = modelFiles(m);
    const model = parseModel(meta, bin);
    const [fast, reference] = [mod.newHeart(model, true), mod.newHeart(model, true)];
    expect(fast.precision()).toBe("f32");
    reference.setPrecision("f64");
    expect(reference.precision()).toBe("f64");
    for (const heart of [fast, reference]) {
      heart.setCurve(255, { kind: "linear", phases: [0, 1], values: [0.5, 0.5] });
      heart.setParams({ maxContraction: 0.3, iterations: 5, dt: 0.01, damping: 1, cycle: 1, volumePreservation: true });
      for (let i = 0; i < 5; i++) heart.step();
    }
    const [a, b] = [Array.from(fast.positions()), Array.from(reference.positions())];
    let gap = 0;
    for (let i = 0; i < a.length; i++) gap = Math.max(gap, Math.abs(a[i] - b[i]));
    // Different round-off (f32 keeps ~7 digits of these unit coordinates), the same shape.
    expect(gap).toBeGreaterThan(0);
    expect(gap).toBeLessThan(1e-5);
    fast.dispose();
    reference.dispose();
  });

  it("a model's transmural share splits the expansion: the wall thickens more", () => {
    const m = cubeGrid(3);
    const plain = modelFiles(m);
    const normals = new Float64Array(3 * m.n).map((_, i) => (i % 3 === 2 ? 1 : 0)); // ⊥ the x fibres
    const { meta, bin } = modelFiles(m, { wall_normal: [normals, [m.n, 3]] });
    const solver = { ...(meta.solver as Record<string, unknown>), transmural_share: 1 };
    const hearts = [mod.newHeart(parseModel(plain.meta, plain.bin), true),
      mod.newHeart(parseModel({ ...meta, solver }, bin), true)];
    expect(hearts.map((h) => h.transmuralShare())).toEqual([0.5, 1]);
    const height = hearts.map((heart) => {
      heart.setCurve(255, { kind: "linear", phases: [0, 1], values: [1, 1] });
      heart.setParams({ maxContraction: 0.3, iterations: 10, dt: 0.01, damping: 1, cycle: 1, volumePreservation: true });
      for (let i = 0; i < 20; i++) heart.step();
      const z = Array.from(heart.positions()).filter((_, i) => i % 3 === 2);
      heart.dispose();
      return Math.max(...z) - Math.min(...z);
    });
    // s^-β along z: 0.7^-0.5 = 1.20 of the paper's split, 0.7^-1 = 1.43 with all of it
    // across the wall; the shapes agree with that order.
    expect(height[1]).toBeGreaterThan(height[0] * 1.05);
  });

  it("a held heart's sliding vertex stays on its pericardium however hard it is pulled", () => {
    const m = cubeGrid(2);
    const bottom = [...Array(9).keys()]; // z = 0: vertices 0..8
    const tris: number[] = [];
    for (let t = 0; t < m.boundary.length; t += 3) {
      const f = Array.from(m.boundary.slice(t, t + 3));
      if (f.every((v) => v < 9)) tris.push(...f);
    }
    const { meta, bin } = modelFiles(m, {
      pericardium_triangles: [new Uint32Array(tris), [tris.length / 3, 3]],
      sliding_vertices: [new Uint32Array(bottom), [9]],
      sliding_stiffness: [new Float64Array(9).fill(1), [9]],
      anchored_vertices: [new Uint32Array([26]), [1]],
    });
    const boundary = { pericardium: true, surface: "pericardium_triangles", sliding: "sliding_vertices",
      stiffness: "sliding_stiffness", anchored: "anchored_vertices", anchor_stiffness: 1 };
    const heart = mod.newHeart(parseModel({ ...meta, boundary }, bin), true);
    heart.setParams({ maxContraction: 0, iterations: 5, dt: 0.01, damping: 1, cycle: 1, volumePreservation: true });
    heart.setForce(4, [0, 0, 50]); // the bottom face's centre, pulled up
    for (let i = 0; i < 5; i++) heart.step();
    // ζ = 1, k = 1: it lands h² f / m = 1e-4 · 50 / 0.01 = 0.5 mm off the face, never further.
    expect(heart.positions()[3 * 4 + 2]).toBeCloseTo(0.5, 9);
    heart.setSupports(null);
    for (let i = 0; i < 5; i++) heart.step();
    expect(heart.positions()[3 * 4 + 2]).toBeGreaterThan(0.5 + 1e-3); // floating, it follows the pull
    heart.dispose();
  });

  it("reports the core's error message for bad parameters", () => {
    const m = cubeGrid(1);
    const { meta, bin } = modelFiles(m);
    const heart = mod.newHeart(parseModel(meta, bin), false);
    expect(() => heart.setParams({ maxContraction: 0.3, iterations: 0, dt: 0.01, damping: 1, cycle: 1,
      volumePreservation: true })).toThrowError(WasmError);
    heart.dispose();
  });
});
