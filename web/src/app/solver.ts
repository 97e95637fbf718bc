// The simulated heart behind the viewer, wherever it runs. `SolverCore` steps the wasm heart
// and measures each frame; a host runs it either in a Web Worker (`WorkerHost`, the page's
// default: a slow solver frame never holds up the drawing, and the two use two cores) or
// on the page itself (`PageHost`: tests, scripts, and the fallback where no worker starts).
// Both take the same commands and give the same reports, so the controller above them does
// not know which runs, and the same frames give bit-identical positions in either.

import { PAPER_TRANSMURAL_SHARE, type CurveSpec, type HeartModel } from "../model/format";
import { CardiokinWasm, DEFAULT_CURVE_LABEL, PreparedChamber, SolverParams, WasmHeart } from "../wasm/heart";
import { pullForces } from "../logic/drag";
import { bounds } from "../logic/mesh";
import type { Vec3 } from "../logic/plane";

export interface Params extends SolverParams {
  anisotropic: boolean;
  /** β, the fibre's expansion's share across the wall (docs/algorithm.md, "Orthotropic split"). */
  transmuralShare: number;
}

/** A^mc per vertex at the page's max contraction `m`: a regional model's values scaled by m
 * over the model's own A^mc (exactly the model's where m is its own), or null. Throws where
 * one would reach 1. */
export function vertexMaxContraction(model: HeartModel, m: number): Float64Array | null {
  const own = model.vertexMaxContraction;
  const base = model.solver.maxContraction;
  if (own === null || m === base) return own;
  if (!(base > 0)) throw new Error("the model's regional max contraction cannot be scaled from an A^mc of 0");
  const scaled = own.map((a) => a * (m / base));
  const top = scaled.reduce((x, y) => Math.max(x, y), 0);
  if (!(top < 1)) {
    throw new Error(`max contraction ${m} takes the model's largest regional A^mc to ${top.toFixed(3)}; it must stay below 1`);
  }
  return scaled;
}

/** Refuses a transmural share outside [0, 1], or other than the paper's on a model without
 * wall normals, before anything changes. */
export function checkTransmuralShare(model: HeartModel, share: number): void {
  if (!(share >= 0 && share <= 1)) throw new Error(`transmural share must be in [0, 1], got ${share}`);
  if (share !== PAPER_TRANSMURAL_SHARE && model.wallNormals === null) {
    throw new Error(`transmural share ${share} needs the model's wall normals, which this model has not`);
  }
}

/** Largest drag pull as a fraction of the heart's radius (a wild drag cannot fling it). */
export const MAX_PULL = 0.35;
/** Fraction of the pull the unconstrained goal moves per frame (see logic/drag.ts). */
export const DRAG_GAIN = 0.25;

/** A pull on `vertex` and its 1-ring towards `target` (mm), recomputed every frame. */
export interface Grab {
  vertex: number;
  ring: Uint32Array;
  target: Vec3;
}

/** What changes the heart between frames, applied in the order sent. */
export type Command =
  | { kind: "params"; params: Params }
  | { kind: "curve"; label: number; curve: CurveSpec }
  | { kind: "time"; t: number }
  | { kind: "reset" }
  | { kind: "grab"; grab: Grab | null };

/** Frames to run: up to `steps`, stopping once `budgetMs` is spent (at least one frame). */
export interface Job {
  /** Given by the host; a report carries its job's. */
  id: number;
  steps: number;
  budgetMs: number;
  /** Whether the report carries the contraction of every vertex (for its colours). */
  contraction: boolean;
  /** Echoed in the report: the controller drops reports of jobs sent before a restart. */
  generation: number;
}

/** A job as the controller asks for it (the host numbers it). */
export type JobSpec = Omit<Job, "id">;

/** No frames: the state as it is, contraction included (a host's first report). */
export const INITIAL_JOB: Job = { id: 0, steps: 0, budgetMs: 0, contraction: true, generation: 0 };

/** The state after a job, and the chamber volumes after each of its frames. */
export interface Report {
  id: number;
  generation: number;
  steps: number;
  time: number;
  positions: Float64Array;
  contraction: Float64Array | null;
  /** Time after each frame (steps long; for a job of no frames, the current time). */
  times: Float64Array;
  /** Volumes (mm³) after each frame, the model's chambers in order, times.length × chambers. */
  volumes: Float64Array;
  /** Solver time per frame over the job, ms. */
  simMs: number;
}

/** The parameters a model starts with (its solver defaults). */
export function initialParams(model: HeartModel): Params {
  const s = model.solver;
  return {
    maxContraction: s.maxContraction, iterations: s.stiffnessIterations, dt: s.dt,
    damping: s.damping, cycle: model.cycle, volumePreservation: s.volumePreservation,
    anisotropic: s.weights === "anisotropic", transmuralShare: s.transmuralShare,
  };
}

/** The curves a model starts with: the default one, then one per label that has its own. */
export function initialCurves(model: HeartModel): Map<number, CurveSpec> {
  return new Map([[DEFAULT_CURVE_LABEL, model.defaultCurve], ...model.curves]);
}

/** One heart in one wasm instance, stepped and measured frame by frame. */
export class SolverCore {
  private readonly heart: WasmHeart;
  private readonly chambers: PreparedChamber[];
  private readonly maxPull: number;
  private params: Params;
  private grab: Grab | null = null;

  constructor(private readonly wasm: CardiokinWasm, private readonly model: HeartModel, params: Params) {
    this.heart = wasm.newHeart(model, params.anisotropic);
    for (const [label, c] of initialCurves(model)) this.heart.setCurve(label, c);
    for (const label of model.excludedLabels) this.heart.setExcluded(label, true);
    this.heart.setParams(params);
    this.params = params;
    this.chambers = model.chambers.map((c) => wasm.prepareChamber(c.triangles, c.openings));
    this.maxPull = MAX_PULL * bounds(model.positions)[1];
  }

  apply(c: Command): void {
    switch (c.kind) {
      case "params":
        this.heart.setParams(c.params);
        if (c.params.anisotropic !== this.params.anisotropic) this.heart.setAnisotropic(c.params.anisotropic);
        if (c.params.transmuralShare !== this.params.transmuralShare) this.setShare(c.params.transmuralShare);
        if (c.params.maxContraction !== this.params.maxContraction && this.model.vertexMaxContraction) {
          this.heart.setVertexMaxContraction(vertexMaxContraction(this.model, c.params.maxContraction));
        }
        this.params = c.params;
        return;
      case "curve":
        this.heart.setCurve(c.label, c.curve);
        return;
      case "time":
        this.heart.setTime(c.t);
        return;
      case "reset":
        this.heart.reset();
        return;
      case "grab":
        if (!c.grab) this.heart.clearForces();
        this.grab = c.grab;
    }
  }

  /** The split about the model's wall normals (a model without them keeps the paper's). */
  private setShare(share: number): void {
    checkTransmuralShare(this.model, share);
    const normals = this.model.wallNormals ?? new Float64Array(3 * this.model.vertexCount);
    this.heart.setTransmuralShare(share, normals);
  }

  run(job: Job): Report {
    const start = performance.now();
    const k = this.chambers.length;
    const times = new Float64Array(Math.max(1, job.steps));
    const volumes = new Float64Array(times.length * k);
    let ran = 0;
    for (; ran < job.steps && (ran === 0 || performance.now() - start < job.budgetMs); ran++) {
      this.pull();
      this.heart.step();
      this.measure(times, volumes, ran);
    }
    const ms = performance.now() - start;
    if (ran === 0) this.measure(times, volumes, 0); // no frames: the state as it is
    const samples = Math.max(1, ran);
    return {
      id: job.id, generation: job.generation, steps: ran, time: this.heart.time(),
      positions: this.heart.positions().slice(),
      contraction: job.contraction ? this.heart.contraction().slice() : null,
      times: times.slice(0, samples), volumes: volumes.slice(0, samples * k), simMs: ran > 0 ? ms / ran : 0,
    };
  }

  private measure(times: Float64Array, volumes: Float64Array, i: number): void {
    times[i] = this.heart.time();
    const ptr = this.heart.positionsPtr();
    const k = this.chambers.length;
    this.chambers.forEach((c, j) => (volumes[i * k + j] = this.wasm.cavityVolume(ptr, c)));
  }

  /** The drag force of this frame, from where the grabbed vertex is now. */
  private pull(): void {
    const g = this.grab;
    if (!g) return;
    const x = this.heart.positions();
    const v = g.vertex;
    const forces = pullForces(v, g.ring, [x[3 * v], x[3 * v + 1], x[3 * v + 2]], g.target, this.model.masses,
      this.params.dt, DRAG_GAIN, this.maxPull);
    for (const f of forces) this.heart.setForce(f.vertex, f.force);
  }
}

/** Where the solver runs, as the controller sees it. */
export interface SolverHost {
  readonly where: "worker" | "page";
  /** The state before any frame. */
  readonly initial: Report;
  /** Sends a command; it applies before any frame asked for after it. */
  send(command: Command): void;
  /**
   * The display loop's frames: runs them now (page, within the job's budget) or owes them
   * (worker: sent one per job as the worker frees up; at most `maxOwed` owed).
   */
  request(job: JobSpec, maxOwed: number): void;
  /** Forgets display frames asked for and not yet sent (a restart makes them moot). */
  discard(): void;
  /** Exactly `job.steps` frames (no budget); resolves once their report is in. */
  run(job: JobSpec): Promise<void>;
  /** The reports that came in since the last call, oldest first; throws the solver's error. */
  take(): Report[];
}

/** The solver on the page's own thread: every call runs at once. */
export class PageHost implements SolverHost {
  readonly where = "page";
  readonly initial: Report;
  private readonly core: SolverCore;
  private reports: Report[] = [];

  constructor(wasm: CardiokinWasm, model: HeartModel, params: Params) {
    this.core = new SolverCore(wasm, model, params);
    this.initial = this.core.run(INITIAL_JOB);
  }

  send(command: Command): void {
    this.core.apply(command);
  }

  request(job: JobSpec): void {
    if (job.steps > 0) this.reports.push(this.core.run({ ...job, id: 0 }));
  }

  discard(): void {} // nothing waits: every request ran at once

  run(job: JobSpec): Promise<void> {
    this.reports.push(this.core.run({ ...job, id: 0, budgetMs: Infinity }));
    return Promise.resolve();
  }

  take(): Report[] {
    const r = this.reports;
    this.reports = [];
    return r;
  }
}
