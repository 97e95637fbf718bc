// The solver behind a message port (the page's Web Worker, here one end of a MessageChannel
// served in the same process): the same frames as on the page, bit for bit; stale reports
// dropped; display jobs coalesced; the solver's errors reach the page.
import { readFileSync } from "node:fs";
import { fileURLToPath } from "node:url";
import { afterEach, beforeAll, describe, expect, it } from "vitest";
import { Controller } from "../src/app/controller";
import { initialParams, PageHost } from "../src/app/solver";
import { Port, serveSolver, startSolver, WorkerHost } from "../src/app/workerHost";
import { HeartModel, parseModel } from "../src/model/format";
import { CardiokinWasm } from "../src/wasm/heart";
import { cubeGrid } from "./meshes";
import { modelFiles } from "./modelFile";
import { RecordingRenderer } from "./renderer";

let module: WebAssembly.Module;
let wasm: CardiokinWasm;
const open: MessagePort[] = [];
beforeAll(async () => {
  module = await WebAssembly.compile(readFileSync(fileURLToPath(new URL("../public/cardiokin.wasm", import.meta.url))));
  wasm = await CardiokinWasm.load(module);
});
afterEach(() => open.splice(0).forEach((p) => p.close()));

/** The 10 mm cube, its surface read as a closed chamber ("box", 1000 mm³), to track volumes. */
function cube(): HeartModel {
  const mesh = cubeGrid(3, 10);
  const { meta, bin } = modelFiles(mesh, { box_triangles: [mesh.boundary, [mesh.boundary.length / 3, 3]] });
  return parseModel({ ...meta, chambers: { box: { triangles: "box_triangles", openings: [] } } }, bin);
}

async function workerHost(model: HeartModel): Promise<WorkerHost> {
  const { port1, port2 } = new MessageChannel();
  open.push(port1, port2);
  serveSolver(port2 as unknown as Port);
  return WorkerHost.start(port1 as unknown as Port, module, model, initialParams(model));
}

/** Resolves once the host has a report (the worker answers asynchronously). */
async function reports(host: WorkerHost, count = 1): Promise<ReturnType<WorkerHost["take"]>> {
  const got: ReturnType<WorkerHost["take"]> = [];
  for (let i = 0; i < 200 && got.length < count; i++) {
    got.push(...host.take());
    await new Promise((r) => setTimeout(r, 5));
  }
  return got;
}

describe("the solver in a worker", () => {
  it("gives the frames the page gives, bit for bit, through parameters, a drag and a reset", async () => {
    const model = cube();
    const apps = [new Controller(wasm, model, new RecordingRenderer()),
      new Controller(wasm, model, new RecordingRenderer(), await workerHost(model))];
    expect(apps.map((a) => a.solver.where)).toEqual(["page", "worker"]);
    const script = async (app: Controller) => {
      app.setParams({ maxContraction: 0.3, iterations: 7 });
      await app.advance(12);
      (app.renderer as RecordingRenderer).picked = { point: app.vertex(63), vertex: 63 };
      app.grabAt(1, 1);
      app.pullTo(1.6, 1);
      await app.advance(8);
      app.release();
      await app.advance(5);
      const mid = [app.positionsChecksum(), app.time(), app.volumes.box];
      app.resetState();
      await app.advance(4);
      return [...mid, app.positionsChecksum(), app.time(), app.steps];
    };
    const [page, worker] = [await script(apps[0]), await script(apps[1])];
    expect(worker).toEqual(page);
    expect(Math.abs(page[2])).toBeGreaterThan(100); // mm³: the box's volume was measured
    expect(page[0]).not.toBe(page[3]); // the drag moved the heart; the reset took it back
  });

  it("drops the report of a job sent before a reset, so the rest shape shows at once", async () => {
    const model = cube();
    const host = await workerHost(model);
    const app = new Controller(wasm, model, new RecordingRenderer(), host);
    app.setParams({ maxContraction: 0.5 });
    const rest = app.positionsChecksum();
    app.tick(0);
    app.tick(100); // a display job of frames for 100 ms
    app.resetState(); // sent while that job runs
    await new Promise((r) => setTimeout(r, 100));
    app.tick(100); // takes in the stale report (and asks for nothing: no time passed)
    expect(app.time()).toBe(0);
    expect(app.positionsChecksum()).toBe(rest);
    expect(app.steps).toBe(0);
  });

  it("sends display frames one per job, two in flight, the rest owed up to the cap", async () => {
    const model = cube();
    const host = await workerHost(model);
    const job = { steps: 2, budgetMs: Infinity, contraction: false, generation: 0 };
    host.request(job, 4); // two jobs of one frame in flight
    for (let i = 0; i < 4; i++) host.request(job, 4); // owed 2 + 2 + 2 + 2, capped at 4
    const settle = () => new Promise((r) => setTimeout(r, 100)); // time for any further report
    expect((await reports(host, 6)).map((r) => r.steps)).toEqual([1, 1, 1, 1, 1, 1]);
    await settle();
    expect(host.take()).toEqual([]); // nothing beyond the cap
    host.request(job, 4); // two in flight again
    host.request(job, 4); // owed, then discarded: a restart makes them moot
    host.discard();
    expect((await reports(host, 2)).map((r) => r.steps)).toEqual([1, 1]);
    await settle();
    expect(host.take()).toEqual([]);
  });

  it("brings the solver's error to the page, with the core's message", async () => {
    const model = cube();
    const host = await workerHost(model);
    host.send({ kind: "curve", label: 300, curve: model.defaultCurve }); // the page would refuse it first
    host.request({ steps: 1, budgetMs: Infinity, contraction: false, generation: 0 }, 4);
    await new Promise((r) => setTimeout(r, 50));
    expect(() => host.take()).toThrowError(/label must be in 0..=255, got 300/);
  });

  it("refuses bad input on the page before it reaches the worker", async () => {
    const model = cube();
    const app = new Controller(wasm, model, new RecordingRenderer(), await workerHost(model));
    expect(() => app.setParams({ dt: -1 })).toThrowError(/dt/);
    expect(() => app.setCurve(300, model.defaultCurve)).toThrowError(/label must be in 0..=255/);
    expect(app.params.dt).toBe(initialParams(model).dt);
    await app.advance(2);
    expect(app.steps).toBe(2);
  });

  it("falls back to the page, saying why, where no Web Worker exists (here: node)", async () => {
    const model = cube();
    const { host, notice } = await startSolver(module, wasm, model, initialParams(model), "worker");
    expect(host.where).toBe("page");
    expect(notice).toMatch(/no Web Workers here/);
    expect((await startSolver(module, wasm, model, initialParams(model), "page")).notice).toBeNull();
  });

  it("a page host starts from the rest state with the volumes measured", () => {
    const model = cube();
    const host = new PageHost(wasm, model, initialParams(model));
    expect(host.initial.steps).toBe(0);
    expect(Array.from(host.initial.positions)).toEqual(Array.from(model.positions));
    expect(host.initial.volumes.length).toBe(1);
    expect(Math.abs(host.initial.volumes[0])).toBeCloseTo(1000, 6); // the 10 mm cube
  });
});
