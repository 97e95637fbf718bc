// The controller driven headless: the real wasm core on a small cube, a recording renderer.
import { readFileSync } from "node:fs";
import { fileURLToPath } from "node:url";
import { beforeAll, describe, expect, it } from "vitest";
import { Controller } from "../src/app/controller";
import { vertexMaxContraction } from "../src/app/solver";
import { parseModel } from "../src/model/format";
import { CardiokinWasm } from "../src/wasm/heart";
import { cubeGrid } from "./meshes";
import { modelFiles } from "./modelFile";
import { RecordingRenderer } from "./renderer";

let wasm: CardiokinWasm;
beforeAll(async () => {
  wasm = await CardiokinWasm.load(readFileSync(fileURLToPath(new URL("../public/cardiokin.wasm", import.meta.url))));
});

function controller(): { app: Controller; r: RecordingRenderer } {
  const { meta, bin } = modelFiles(cubeGrid(3, 10));
  const r = new RecordingRenderer();
  return { app: new Controller(wasm, parseModel(meta, bin), r), r };
}

describe("Controller (headless)", () => {
  it("a vertical stroke cuts the cube at x = 5: the cap is the 10 × 10 mm section", () => {
    const { app, r } = controller();
    expect(app.cut(0, -0.5, 0, 0.5)).toBe(true);
    app.draw();
    const cap = r.frames.at(-1)!.cap!;
    expect(cap.count).toBeGreaterThan(0);
    for (let i = 0; i < cap.count; i++) expect(cap.positions[3 * i]).toBeCloseTo(5, 4); // f32
    expect(r.frames.at(-1)!.clip!.normal[1]).toBeCloseTo(0, 12);
    app.clearCut();
    app.draw();
    expect(r.frames.at(-1)!.cap).toBeNull();
  });

  it("peeling at depth 0.5 (depth = x/10 here) shows the layer x >= 5 mm", () => {
    const { app, r } = controller();
    app.setPeel(0.5);
    app.draw();
    const layer = r.frames.at(-1)!.layer!;
    expect(layer.count).toBeGreaterThan(0);
    for (let i = 0; i < layer.count; i++) expect(layer.positions[3 * i]).toBeGreaterThanOrEqual(5 - 1e-4);
    app.setPeel(0);
    app.draw();
    expect(r.frames.at(-1)!.layer).toBeNull();
  });

  it("a drag pulls the grabbed vertex; release stops the force", async () => {
    const { app, r } = controller();
    app.setParams({ maxContraction: 0 });
    const v = 63; // the corner (10, 10, 10)
    r.picked = { point: app.vertex(v), vertex: v };
    expect(app.grabAt(1, 1)).toBe(true);
    app.pullTo(1.6, 1); // 3 mm to the right in the view plane
    await app.advance(10);
    const pulled = app.vertex(v);
    expect(pulled[0]).toBeGreaterThan(10.5); // mm: moved towards the target
    app.release();
    expect(app.grabbed()).toBeNull();
    await app.advance(100);
    expect(app.shapeChange(v)).toBeLessThan(0.05 * Math.abs(pulled[0] - 10)); // recovered
  });

  it("draws only when something changed: a report, a tool, the view; or every frame when asked", () => {
    const { app, r } = controller();
    app.tick(0); // the first picture
    expect(r.frames.length).toBe(1);
    app.clock.toggle(); // paused: no reports
    app.tick(20);
    app.tick(40);
    expect(r.frames.length).toBe(1);
    app.setColourMode("activation");
    app.tick(60);
    expect(r.frames.length).toBe(2);
    app.drawEveryFrame = true;
    app.tick(80);
    app.tick(100);
    expect(r.frames.length).toBe(4);
    app.drawEveryFrame = false;
    app.clock.toggle(); // beating: every frame brings a report
    app.tick(120);
    app.tick(140);
    expect(r.frames.length).toBe(6);
    expect(app.steps).toBe(4); // 20 ms a frame, dt = 10 ms
  });

  it("the frame rate counts the frames drawn: 50 fps beating at 20 ms a frame, 0 when still", () => {
    const { app } = controller();
    let t = 0;
    for (; t <= 1200; t += 20) app.tick(t);
    expect(app.fps).toBeCloseTo(50, 6);
    app.clock.toggle();
    for (; t <= 2400; t += 20) app.tick(t);
    expect(app.fps).toBe(0);
  });

  it("parameters take effect while it runs; a bad one changes nothing", async () => {
    const { app } = controller();
    await app.advance(3);
    expect(() => app.setParams({ iterations: 0 })).toThrowError();
    expect(app.params.iterations).toBe(5);
    app.setParams({ cycle: 2 });
    expect(app.params.cycle).toBe(2);
    expect(app.phase()).toBeCloseTo(0.03 / 2, 12);
  });

  it("the transmural share changes the beat where the model has wall normals, and only there", async () => {
    const mesh = cubeGrid(3, 10);
    const normals = new Float64Array(3 * mesh.n).map((_, i) => (i % 3 === 2 ? 1 : 0)); // ⊥ the x fibres
    const split = modelFiles(mesh, { wall_normal: [normals, [mesh.n, 3]] });
    const meta = { ...split.meta, solver: { ...(split.meta.solver as object), transmural_share: 0.5 } };
    const model = parseModel(meta, split.bin);
    const beat = async (share: number | null) => {
      const app = new Controller(wasm, model, new RecordingRenderer());
      app.setParams({ maxContraction: 0.3 });
      if (share !== null) app.setParams({ transmuralShare: share });
      await app.advance(20);
      const z = Array.from({ length: mesh.n }, (_, i) => app.vertex(i)[2]);
      return Math.max(...z) - Math.min(...z);
    };
    // Every expansion across z (the wall normal here): the cube grows taller than at 0.5.
    const [paper, thick] = [await beat(null), await beat(1)];
    expect(thick).toBeGreaterThan(paper * 1.02);
    const { app } = controller(); // no wall normals: only the paper's split
    expect(app.model.wallNormals).toBeNull();
    expect(() => app.setParams({ transmuralShare: 0.8 })).toThrowError(/needs the model's wall normals/);
    expect(() => app.setParams({ transmuralShare: 1.5 })).toThrowError(/in \[0, 1\]/);
    expect(app.params.transmuralShare).toBe(0.5);
  });

  it("a regional A^mc scales with the max-contraction slider and refuses to reach 1", async () => {
    const mesh = cubeGrid(3, 10);
    const amc = new Float64Array(mesh.n).map((_, i) => (mesh.positions[3 * i] > 5 ? 0.6 : 0.3));
    const { meta, bin } = modelFiles(mesh, { vertex_max_contraction: [amc, [mesh.n]] });
    const model = parseModel(meta, bin); // its A^mc: 0.3
    expect(Array.from(model.vertexMaxContraction ?? [])).toEqual(Array.from(amc));
    expect(vertexMaxContraction(model, 0.3)).toBe(model.vertexMaxContraction); // the model's own
    expect(Array.from(vertexMaxContraction(model, 0.15) ?? [])).toEqual(Array.from(amc, (a) => a * 0.5));
    expect(() => vertexMaxContraction(model, 0.5)).toThrowError(/largest regional A\^mc to 1.000/);
    const height = async (regional: boolean, m: number) => {
      const plain = modelFiles(mesh);
      const app = new Controller(wasm, regional ? model : parseModel(plain.meta, plain.bin), new RecordingRenderer());
      app.setParams({ maxContraction: m });
      await app.advance(20);
      const x = Array.from({ length: mesh.n }, (_, i) => app.vertex(i)[0]);
      return Math.max(...x) - Math.min(...x); // the fibres run along x
    };
    // Half the cube at twice the A^mc shortens it more along its fibres than A^mc 0.3 alone.
    expect(await height(true, 0.3)).toBeLessThan(await height(false, 0.3) - 0.05);
    const { app } = controller();
    expect(() => app.setParams({ maxContraction: 0.8 })).not.toThrowError(); // no regional values
  });
});
