// The viewer's controller: the simulated heart, its clock, readouts and tools, and what is
// drawn each frame. No DOM here: the page's panel and pointer code call it, the renderer
// sits behind an interface, so the logic can be driven by tests and the benchmark alike.

import type { CurveSpec, HeartModel } from "../model/format";
import type { CardiokinWasm } from "../wasm/heart";
import {
  checkTransmuralShare, initialCurves, initialParams, PageHost, Params, Report, SolverHost, vertexMaxContraction,
} from "./solver";
import { Clock, phaseOf } from "../logic/clock";
import { VolumeTracker } from "../logic/volumes";
import { applyInterp, clipTriangles, Interp, planeDistances, sliceTets } from "../logic/slice";
import { flip, Plane, planeFromStroke, Vec3 } from "../logic/plane";
import { rayPlane } from "../logic/drag";
import { bounds, checksum, edgeLengths, meanPairDistance, neighbours, shapeChange, tetEdges, vertexStrain }
  from "../logic/mesh";
import { labelColours, rampColours, range } from "../logic/colors";
import { deformedFibre, FibreMap, fibreMap } from "../logic/fibers";
import type { Frame, Renderer, Soup } from "../render/types";

export type { Params } from "./solver";
export type ColourMode = "label" | "activation" | "contraction" | "strain";
export type Tool = "orbit" | "cut" | "drag";

interface Grab {
  vertex: number;
  ring: Uint32Array;
  planePoint: Vec3;
  planeNormal: Vec3;
  target: Vec3;
}

/** Simulation time allowed per display frame on the page, ms (the rest of a 60 Hz frame draws). */
const SIM_BUDGET_MS = 12;
/** Lowest drawing resolution, as a fraction of the display's. */
const MIN_SCALE = 0.5;
/** How far the view turns after a cut to show the section face (rad, 35°). */
const SECTION_TURN = (35 * Math.PI) / 180;
/** At most this many fibre segments are drawn (SwiftShader draws on the CPU). */
const MAX_FIBRES = 6000;

export class Controller {
  readonly solver: SolverHost;
  readonly clock: Clock;
  params: Params;
  readonly curves: Map<number, CurveSpec>;
  readonly trackers = new Map<string, VolumeTracker>();
  readonly centre: Vec3;
  readonly radius: number;
  // Connectivity is built on first use (drag, strain, fibres), not before the first frame.
  private connectivity: { edges: Uint32Array; restLengths: Float64Array; offsets: Uint32Array;
    indices: Uint32Array } | null = null;
  private fibres: FibreMap | null = null;
  private readonly positions32: Float32Array;
  private readonly colours: Float32Array;
  private readonly scratch: Float32Array;
  private coloursDirty = true;
  private currentColourMode: ColourMode = "label";
  private fibresShown = false;
  /** Draw every display frame (the benchmark's drawing-only rate), not only on a change. */
  drawEveryFrame = false;
  /** Something drawn changed since the last draw (beyond the solver's reports and the view). */
  private stale = true;
  tool: Tool = "orbit";
  cutPlane: Plane | null = null;
  peelDepth = 0;
  private layer: Interp | null = null;
  private layerSoup: Soup | null = null;
  private capSoup: Soup = { positions: new Float32Array(0), colours: new Float32Array(0), count: 0 };
  private fibreSoup: Soup = { positions: new Float32Array(0), colours: null, count: 0 };
  private grab: Grab | null = null;
  frames = 0;
  steps = 0;
  /** How often the drawn heart changed (takes of new reports; each is drawn). */
  updates = 0;
  /** Frames drawn per second, over the last half second or more (0 while nothing changes). */
  fps = 0;
  private fpsWindow: { start: number; frames: number } | null = null;
  simMs = 0;
  // The heart as the last report left it (the solver may be in a worker).
  private positions: Float64Array;
  private contraction: Float64Array | null;
  private t: number;
  private readonly restVolumes: Float64Array;
  /** Raised by every restart of the volume tracking: reports of older jobs are dropped. */
  private generation = 0;
  private lastNow: number | null = null;
  private lastSimMs = 0;
  /** JavaScript time of one draw (smoothed), ms; the GPU's share comes on top. */
  drawMs = 0;
  private renderMs = 0;
  private sinceScale = 0;
  thickness = NaN;
  volumes: Record<string, number> = {};

  /**
   * The solver host must have been started with the model's initial parameters
   * (solver.initialParams); without one, the solver runs on the page.
   */
  constructor(readonly wasm: CardiokinWasm, readonly model: HeartModel, readonly renderer: Renderer,
              solver?: SolverHost) {
    this.params = initialParams(model);
    this.solver = solver ?? new PageHost(wasm, model, this.params);
    this.clock = new Clock(this.params.dt);
    this.curves = initialCurves(model);
    for (const c of model.chambers) this.trackers.set(c.name, new VolumeTracker(model.cycle));
    const first = this.solver.initial;
    this.positions = first.positions;
    this.contraction = first.contraction;
    this.t = first.time;
    this.restVolumes = first.volumes;
    this.absorb([first]);
    const n = model.vertexCount;
    this.positions32 = new Float32Array(3 * n);
    this.colours = new Float32Array(3 * n);
    this.scratch = new Float32Array(n);
    [this.centre, this.radius] = bounds(model.positions);
    renderer.setModel(model.boundary, n, this.centre, this.radius, model.axis);
  }

  private mesh(): { edges: Uint32Array; restLengths: Float64Array; offsets: Uint32Array; indices: Uint32Array } {
    if (!this.connectivity) {
      const edges = tetEdges(this.model.tets, this.model.vertexCount);
      this.connectivity = { edges, restLengths: edgeLengths(this.model.positions, edges),
        ...neighbours(edges, this.model.vertexCount) };
    }
    return this.connectivity;
  }

  private fibreMap(): FibreMap {
    if (!this.fibres) {
      const { offsets, indices } = this.mesh();
      this.fibres = fibreMap(this.model.positions, this.model.fibers, offsets, indices);
    }
    return this.fibres;
  }

  get colourMode(): ColourMode {
    return this.currentColourMode;
  }

  get showFibres(): boolean {
    return this.fibresShown;
  }

  set showFibres(show: boolean) {
    this.fibresShown = show;
    this.invalidate();
  }

  /** The picture is out of date: the next display frame draws. */
  invalidate(): void {
    this.stale = true;
  }

  // -- simulation ------------------------------------------------------------------------
  /** Runs exactly `count` solver frames (paused stepping, tests, the benchmark). */
  async advance(count: number): Promise<void> {
    await this.solver.run(this.job(count, Infinity));
    this.absorb(this.solver.take());
  }

  private job(steps: number, budgetMs: number) {
    return { steps, budgetMs, contraction: this.colourMode === "contraction", generation: this.generation };
  }

  /** Takes in the solver's reports: the latest state, and every frame's volumes. */
  private absorb(reports: Report[]): void {
    const fresh = reports.filter((r) => r.generation === this.generation); // older: sent before a restart
    if (fresh.length > 0) this.updates++;
    for (const r of fresh) {
      this.positions = r.positions;
      this.t = r.time;
      this.contraction = r.contraction ?? this.contraction;
      this.record(r.times, r.volumes);
      this.steps += r.steps;
      this.stale = true;
      if (r.steps > 0) this.simMs = this.simMs === 0 ? r.simMs : 0.9 * this.simMs + 0.1 * r.simMs;
    }
  }

  private record(times: Float64Array, volumes: Float64Array): void {
    const names = [...this.trackers.keys()];
    const k = names.length;
    for (let i = 0; i < times.length; i++) {
      names.forEach((name, j) => {
        const v = volumes[i * k + j];
        this.volumes[name] = v;
        this.trackers.get(name)!.add(times[i], v);
      });
    }
  }

  /**
   * One display frame at time `now` (ms): the steps real time asks for, then the drawing,
   * only where something changed (a report came in, the view moved, a tool acted): a still
   * picture costs nothing, and the CPU left over goes to the solver.
   */
  tick(now: number): void {
    const elapsed = this.lastNow === null ? 0 : now - this.lastNow;
    this.countFps(now);
    this.lastNow = now;
    const start = performance.now();
    this.solver.request(this.job(this.clock.advance(elapsed), SIM_BUDGET_MS), this.clock.maxSteps);
    this.absorb(this.solver.take());
    this.lastSimMs = performance.now() - start;
    if (!(this.stale || this.drawEveryFrame || this.renderer.viewChanged())) return;
    this.draw();
    if (elapsed > 0) this.adaptResolution(elapsed - this.lastSimMs);
  }

  private countFps(now: number): void {
    const w = this.fpsWindow;
    if (w === null || now < w.start) {
      this.fpsWindow = { start: now, frames: this.frames };
    } else if (now - w.start >= 500) {
      this.fps = ((this.frames - w.frames) * 1000) / (now - w.start);
      this.fpsWindow = { start: now, frames: this.frames };
    }
  }

  /**
   * Dynamic resolution: WebGL may draw on the CPU (SwiftShader), where the pixel count sets
   * the frame time. Lowers the drawing resolution while the non-simulation part of a frame
   * takes over 20 ms (smoothed), raises it again below 10 ms.
   */
  private adaptResolution(renderMs: number): void {
    this.renderMs = this.renderMs === 0 ? renderMs : 0.9 * this.renderMs + 0.1 * renderMs;
    if (++this.sinceScale < 20) return;
    const scale = this.renderer.scale();
    if (this.renderMs > 20 && scale > MIN_SCALE) this.renderer.setScale(Math.max(MIN_SCALE, scale * 0.85));
    else if (this.renderMs < 10 && scale < 1) this.renderer.setScale(Math.min(1, scale / 0.85));
    else return;
    this.sinceScale = 0;
    this.stale = true;
  }

  time(): number {
    return this.t;
  }

  phase(): number {
    return phaseOf(this.t, this.params.cycle);
  }

  /** Scrubbing: moves the clock; the shape follows on the next frames. */
  setTime(t: number): void {
    this.t = Math.max(0, t);
    this.solver.send({ kind: "time", t: this.t });
    this.restartTracking();
  }

  setParams(change: Partial<Params>): void {
    const next = { ...this.params, ...change };
    this.wasm.checkParams(next); // throws, naming the parameter, before anything changes
    checkTransmuralShare(this.model, next.transmuralShare);
    vertexMaxContraction(this.model, next.maxContraction); // throws where a regional A^mc reaches 1
    this.solver.send({ kind: "params", params: next });
    this.params = next;
    this.clock.dt = next.dt;
    for (const tr of this.trackers.values()) tr.cycle = next.cycle;
    this.restartTracking();
    if (this.colourMode === "contraction") this.coloursDirty = true;
  }

  setCurve(label: number, curve: CurveSpec): void {
    this.wasm.checkCurve(label, curve);
    this.solver.send({ kind: "curve", label, curve });
    this.curves.set(label, curve);
    this.restartTracking();
  }

  private restartTracking(): void {
    this.generation++;
    this.solver.discard();
    for (const tr of this.trackers.values()) tr.restart();
  }

  /** Rest shape, time 0, no forces, no cut or peel (known here without waiting for the solver). */
  resetState(): void {
    this.release();
    this.solver.send({ kind: "reset" });
    this.positions = this.model.positions;
    this.t = 0;
    this.invalidate();
    this.cutPlane = null;
    this.setPeel(0);
    this.restartTracking();
    for (const tr of this.trackers.values()) {
      tr.last = [];
      tr.summary = null;
    }
    this.record(new Float64Array([0]), this.restVolumes);
  }

  ef(name: string): number | null {
    return this.trackers.get(name)?.summary?.ef ?? null;
  }

  // -- tools -----------------------------------------------------------------------------
  /** Cuts by the plane through the screen stroke (ndc ends) and the view direction. */
  cut(x0: number, y0: number, x1: number, y1: number): boolean {
    const r0 = this.renderer.ray(x0, y0);
    const r1 = this.renderer.ray(x1, y1);
    const p0: Vec3 = [r0.origin[0] + r0.dir[0], r0.origin[1] + r0.dir[1], r0.origin[2] + r0.dir[2]];
    const p1: Vec3 = [r1.origin[0] + r1.dir[0], r1.origin[1] + r1.dir[1], r1.origin[2] + r1.dir[2]];
    const plane = planeFromStroke(p0, p1, r0.dir);
    if (!plane) return false;
    this.cutPlane = plane;
    this.showSection();
    this.invalidate();
    return true;
  }

  /** The cut plane holds the view direction, so its face is seen edge-on: turn to face it. */
  private showSection(): void {
    const n = this.cutPlane!.normal;
    this.renderer.turn([-n[0], -n[1], -n[2]], SECTION_TURN);
  }

  flipCut(): void {
    if (!this.cutPlane) return;
    this.cutPlane = flip(this.cutPlane);
    this.invalidate();
    this.renderer.turn(this.cutPlane.normal.map((v) => -v) as Vec3, 2 * SECTION_TURN);
  }

  clearCut(): void {
    this.cutPlane = null;
    this.invalidate();
  }

  /** Shows only the myocardium at transmural depth >= depth (0 shows everything). */
  setPeel(depth: number): void {
    this.peelDepth = Math.min(0.98, Math.max(0, depth));
    this.invalidate();
    if (this.peelDepth <= 0) {
      this.layer = null;
      this.layerSoup = null;
      return;
    }
    const d = this.model.depth;
    this.layer = concat(clipTriangles(this.model.boundary, d, this.peelDepth),
      sliceTets(this.model.tets, d, this.peelDepth));
    this.layerSoup = { positions: new Float32Array(3 * this.layer.count),
      colours: new Float32Array(3 * this.layer.count), count: this.layer.count };
    this.coloursDirty = true;
  }

  /** Grabs the surface under the pointer (ndc); false when it misses the heart. */
  grabAt(x: number, y: number): boolean {
    const pick = this.renderer.pick(x, y);
    if (!pick) return false;
    const v = pick.vertex;
    const { offsets, indices } = this.mesh();
    const ring = indices.slice(offsets[v], offsets[v + 1]);
    const p = this.vertex(v);
    this.grab = { vertex: v, ring, planePoint: p, planeNormal: this.renderer.viewDirection(), target: p };
    this.solver.send({ kind: "grab", grab: { vertex: v, ring, target: p } });
    this.invalidate();
    return true;
  }

  /** Moves the pull target under the pointer, in the plane facing the viewer. */
  pullTo(x: number, y: number): void {
    if (!this.grab) return;
    const r = this.renderer.ray(x, y);
    const hit = rayPlane(r.origin, r.dir, this.grab.planePoint, this.grab.planeNormal);
    if (!hit) return;
    this.grab.target = hit;
    this.invalidate();
    this.solver.send({ kind: "grab", grab: { vertex: this.grab.vertex, ring: this.grab.ring, target: hit } });
  }

  release(): void {
    if (this.grab) this.solver.send({ kind: "grab", grab: null });
    this.grab = null;
    this.invalidate();
  }

  grabbed(): number | null {
    return this.grab?.vertex ?? null;
  }

  /** The mean of all vertex positions (drags move the whole heart a little). */
  centroid(): Vec3 {
    const p = this.positions;
    const c: Vec3 = [0, 0, 0];
    for (let i = 0; i < p.length; i++) c[i % 3] += p[i];
    const n = p.length / 3;
    return [c[0] / n, c[1] / n, c[2] / n];
  }

  /** The shape's departure from rest around vertex v, mm (rigid motions excluded). */
  shapeChange(v: number): number {
    return shapeChange(this.model.positions, this.positions, v);
  }

  vertex(i: number): Vec3 {
    const p = this.positions;
    return [p[3 * i], p[3 * i + 1], p[3 * i + 2]];
  }

  setColourMode(mode: ColourMode): void {
    this.currentColourMode = mode;
    this.coloursDirty = true;
    this.invalidate();
  }

  // -- drawing ---------------------------------------------------------------------------
  draw(): void {
    const start = performance.now();
    this.stale = false;
    const x64 = this.positions;
    const x = this.positions32;
    x.set(x64);
    const colours = this.updateColours(x);
    if (this.layer && this.layerSoup) {
      applyInterp(this.layer, x, this.layerSoup.positions);
      if (colours) applyInterp(this.layer, this.colours, this.layerSoup.colours as Float32Array);
    }
    const frame: Frame = {
      positions: x,
      colours,
      layer: this.layerSoup,
      layerVertices: this.layer ? this.layer.a : null,
      cap: this.cutPlane ? this.section(x, this.cutPlane) : null,
      fibres: this.showFibres ? this.fibreSegments(x) : null,
      clip: this.cutPlane,
      marker: this.grab ? this.vertex(this.grab.vertex) : null,
      pullTarget: this.grab ? this.grab.target : null,
    };
    this.renderer.draw(frame);
    this.frames++;
    const ms = performance.now() - start;
    this.drawMs = this.drawMs === 0 ? ms : 0.9 * this.drawMs + 0.1 * ms;
  }

  private updateColours(x: Float32Array): Float32Array | null {
    const mode = this.colourMode;
    if (!this.coloursDirty && (mode === "label" || mode === "activation")) return null;
    this.coloursDirty = false;
    if (mode === "label") labelColours(this.model.labels, this.colours);
    else if (mode === "activation") {
      const [lo, hi] = range(this.model.activation);
      rampColours(this.model.activation, lo, hi, this.colours);
    } else if (mode === "contraction") {
      if (!this.contraction) return null; // until the solver's next report
      rampColours(this.contraction, 0, Math.max(1e-6, this.params.maxContraction), this.colours);
    } else {
      // ±20 %: the span of fibre shortening and wall thickening in a beat.
      const { edges, restLengths } = this.mesh();
      rampColours(vertexStrain(x, edges, restLengths, this.scratch), -0.2, 0.2, this.colours);
    }
    return this.colours;
  }

  private section(x: Float32Array, plane: Plane): Soup {
    const s = planeDistances(x, plane.normal, plane.d, this.scratch);
    const depth = this.model.depth;
    const tets = this.model.tets;
    const level = this.peelDepth;
    const keep = level > 0 ? (t: number) => depth[tets[4 * t]] >= level && depth[tets[4 * t + 1]] >= level &&
      depth[tets[4 * t + 2]] >= level && depth[tets[4 * t + 3]] >= level : undefined;
    const ip = sliceTets(tets, s, 0, keep);
    if (this.capSoup.positions.length < 3 * ip.count) {
      const size = 3 * Math.ceil(ip.count * 1.5);
      this.capSoup = { positions: new Float32Array(size), colours: new Float32Array(size), count: 0 };
    }
    applyInterp(ip, x, this.capSoup.positions);
    applyInterp(ip, this.colours, this.capSoup.colours as Float32Array);
    this.capSoup.count = ip.count;
    return this.capSoup;
  }

  private fibreSegments(x: Float32Array): Soup {
    const n = this.model.vertexCount;
    const depth = this.model.depth;
    const level = this.peelDepth;
    // Near the visible layer only: deeper fibres are hidden by it anyway.
    const shown = (r: number) => level <= 0 || (depth[r] >= level && depth[r] <= level + 0.15);
    const stride = Math.max(1, Math.ceil(n / MAX_FIBRES));
    const half = 0.04 * this.radius;
    if (this.fibreSoup.positions.length < 6 * Math.ceil(n / stride)) {
      this.fibreSoup = { positions: new Float32Array(6 * Math.ceil(n / stride)), colours: null, count: 0 };
    }
    const out = this.fibreSoup.positions;
    const map = this.fibreMap();
    const f = [0, 0, 0];
    let k = 0;
    for (let r = 0; r < n; r += stride) {
      if (!shown(r) || !deformedFibre(map, x, r, f)) continue;
      for (let c = 0; c < 3; c++) {
        out[6 * k + c] = x[3 * r + c] - half * f[c];
        out[6 * k + 3 + c] = x[3 * r + c] + half * f[c];
      }
      k++;
    }
    this.fibreSoup.count = 2 * k;
    return this.fibreSoup;
  }

  /** Wall thickness of the LV, mm (NaN for models without LV landmarks). */
  wallThickness(): number {
    const pairs = this.model.thicknessPairs;
    return pairs ? meanPairDistance(this.positions, pairs) : NaN;
  }

  positionsChecksum(): number {
    return checksum(this.positions);
  }

  layerTriangles(): number {
    return this.layerSoup ? this.layerSoup.count / 3 : 0;
  }

  capTriangles(): number {
    return this.cutPlane ? this.capSoup.count / 3 : 0;
  }
}

function concat(a: Interp, b: Interp): Interp {
  const count = a.count + b.count;
  const out: Interp = { a: new Uint32Array(count), b: new Uint32Array(count), w: new Float32Array(count), count };
  out.a.set(a.a.subarray(0, a.count));
  out.a.set(b.a.subarray(0, b.count), a.count);
  out.b.set(a.b.subarray(0, a.count));
  out.b.set(b.b.subarray(0, b.count), a.count);
  out.w.set(a.w.subarray(0, a.count));
  out.w.set(b.w.subarray(0, b.count), a.count);
  return out;
}
