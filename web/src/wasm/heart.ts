// The only code that touches the wasm module's memory: a typed wrapper of the C ABI in
// docs/web.md. Arrays are copied in through ck_alloc; views into the module's memory are
// made fresh on every read, since memory growth detaches the old buffer.

import type { CurveSpec, HeartModel, Supports } from "../model/format";

type Ptr = number;

interface Exports {
  memory: WebAssembly.Memory;
  ck_alloc(bytes: number): Ptr;
  ck_free(ptr: Ptr, bytes: number): void;
  ck_error_ptr(): Ptr;
  ck_error_len(): number;
  ck_heart_new(rest: Ptr, n: number, tets: Ptr, m: number, fibers: Ptr, masses: Ptr,
               labels: Ptr, delay: Ptr, weights: number): Ptr;
  ck_heart_free(h: Ptr): void;
  ck_heart_set_curve(h: Ptr, label: number, kind: number, phases: Ptr, values: Ptr, k: number): number;
  ck_heart_set_excluded(h: Ptr, label: number, excluded: number): number;
  ck_heart_set_params(h: Ptr, maxContraction: number, iterations: number, dt: number,
                      damping: number, cycle: number, volumePreservation: number): number;
  ck_heart_set_weights(h: Ptr, weights: number): number;
  ck_heart_set_precision(h: Ptr, precision: number): number;
  ck_heart_precision(h: Ptr): number;
  ck_heart_set_region_rings(h: Ptr, rings: number): number;
  ck_heart_region_rings(h: Ptr): number;
  ck_heart_set_transmural_share(h: Ptr, share: number, normals: Ptr): number;
  ck_heart_transmural_share(h: Ptr): number;
  ck_heart_set_vertex_max_contraction(h: Ptr, values: Ptr): number;
  ck_heart_set_supports(h: Ptr, surface: Ptr, k: number, sliding: Ptr, ns: number, stiffness: Ptr,
                        anchored: Ptr, na: number, anchorStiffness: number, placing: Ptr, np: number): number;
  ck_heart_clear_supports(h: Ptr): number;
  ck_heart_step(h: Ptr): number;
  ck_heart_time(h: Ptr): number;
  ck_heart_set_time(h: Ptr, t: number): void;
  ck_heart_positions(h: Ptr): Ptr;
  ck_heart_contraction(h: Ptr): Ptr;
  ck_heart_set_force(h: Ptr, vertex: number, fx: number, fy: number, fz: number): number;
  ck_heart_clear_forces(h: Ptr): void;
  ck_heart_reset(h: Ptr): void;
  ck_check_params(maxContraction: number, iterations: number, dt: number, damping: number, cycle: number,
                  volumePreservation: number): number;
  ck_check_curve(label: number, kind: number, phases: Ptr, values: Ptr, k: number): number;
  ck_curve_eval(kind: number, phases: Ptr, values: Ptr, k: number, phase: number): number;
  ck_cavity_volume(positions: Ptr, tris: Ptr, k: number, loops: Ptr, loopLengths: Ptr, nLoops: number): number;
}

export class WasmError extends Error {}

export interface SolverParams {
  maxContraction: number;
  iterations: number;
  dt: number;
  damping: number;
  cycle: number;
  volumePreservation: boolean;
}

/** The float type of the shape matching: a heart starts in f32, the page's real-time path. */
export type Precision = "f32" | "f64";
const PRECISION_CODES: Record<Precision, number> = { f32: 0, f64: 1 };

/** Label id of the default curve in ck_heart_set_curve. */
export const DEFAULT_CURVE_LABEL = 255;

const KIND = { linear: 0, smooth: 1 } as const;

/** A block of module memory holding one typed array, kept for the module's lifetime. */
interface Block {
  ptr: Ptr;
  bytes: number;
}

export class CardiokinWasm {
  private readonly ex: Exports;

  private constructor(instance: WebAssembly.Instance) {
    this.ex = instance.exports as unknown as Exports;
  }

  /** Instantiates the module; any import it declares is stubbed to fail loudly. */
  static async load(source: BufferSource | WebAssembly.Module): Promise<CardiokinWasm> {
    const module = source instanceof WebAssembly.Module ? source : await WebAssembly.compile(source);
    const imports: Record<string, Record<string, WebAssembly.ImportValue>> = {};
    for (const imp of WebAssembly.Module.imports(module)) {
      imports[imp.module] ??= {};
      imports[imp.module][imp.name] = () => {
        throw new WasmError(`cardiokin.wasm called the missing import ${imp.module}.${imp.name}`);
      };
    }
    return new CardiokinWasm(await WebAssembly.instantiate(module, imports));
  }

  /** The compiled module at url: one compilation serves the page and its solver worker. */
  static async compile(url: string): Promise<WebAssembly.Module> {
    const resp = await fetch(url);
    if (!resp.ok) throw new WasmError(`${url}: HTTP ${resp.status}`);
    return WebAssembly.compile(await resp.arrayBuffer());
  }

  static async fetch(url: string): Promise<CardiokinWasm> {
    return CardiokinWasm.load(await CardiokinWasm.compile(url));
  }

  lastError(): string {
    const ptr = this.ex.ck_error_ptr();
    const len = this.ex.ck_error_len();
    return new TextDecoder().decode(new Uint8Array(this.ex.memory.buffer, ptr, len).slice());
  }

  check(status: number, what: string): void {
    if (status !== 0) throw new WasmError(`${what}: ${this.lastError()}`);
  }

  /** Copies a typed array into fresh module memory (8-byte aligned by ck_alloc). */
  copyIn(data: Float64Array | Uint32Array | Uint8Array): Block {
    const bytes = Math.max(8, data.byteLength);
    const ptr = this.ex.ck_alloc(bytes);
    if (ptr === 0) throw new WasmError(`ck_alloc(${bytes}) failed: ${this.lastError()}`);
    new Uint8Array(this.ex.memory.buffer, ptr, data.byteLength)
      .set(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
    return { ptr, bytes };
  }

  free(block: Block): void {
    this.ex.ck_free(block.ptr, block.bytes);
  }

  /** Runs fn with the arrays copied into module memory, freed afterwards. */
  withArrays<T>(arrays: (Float64Array | Uint32Array | Uint8Array)[], fn: (ptrs: Ptr[]) => T): T {
    const blocks = arrays.map((a) => this.copyIn(a));
    try {
      return fn(blocks.map((b) => b.ptr));
    } finally {
      blocks.forEach((b) => this.free(b));
    }
  }

  f64View(ptr: Ptr, count: number): Float64Array {
    return new Float64Array(this.ex.memory.buffer, ptr, count);
  }

  /** A curve's value at a phase in [0, 1) (the core's evaluation, for the curve editor). */
  curveEval(curve: CurveSpec, phase: number): number {
    return this.curveEvalMany(curve, [phase])[0];
  }

  curveEvalMany(curve: CurveSpec, phases: ArrayLike<number>): Float64Array {
    const out = new Float64Array(phases.length);
    this.withArrays([new Float64Array(curve.phases), new Float64Array(curve.values)], ([p, v]) => {
      for (let i = 0; i < phases.length; i++) {
        out[i] = this.ex.ck_curve_eval(KIND[curve.kind], p, v, curve.phases.length, phases[i]);
      }
    });
    return out;
  }

  /** Refuses parameters as WasmHeart.setParams would, with the core's message, without a heart. */
  checkParams(p: SolverParams): void {
    this.check(this.ex.ck_check_params(p.maxContraction, p.iterations, p.dt, p.damping, p.cycle,
      p.volumePreservation ? 1 : 0), "parameters");
  }

  /** Refuses a curve as WasmHeart.setCurve would, without a heart. */
  checkCurve(label: number, curve: CurveSpec): void {
    const status = this.withArrays([new Float64Array(curve.phases), new Float64Array(curve.values)],
      ([p, v]) => this.ex.ck_check_curve(label, KIND[curve.kind], p, v, curve.phases.length));
    this.check(status, `curve of label ${label}`);
  }

  newHeart(model: HeartModel, anisotropic: boolean): WasmHeart {
    return new WasmHeart(this, this.ex, model, anisotropic);
  }

  /** A chamber's cavity volume for positions already in module memory. */
  cavityVolume(positions: Ptr, chamber: PreparedChamber): number {
    return this.ex.ck_cavity_volume(positions, chamber.tris.ptr, chamber.triCount, chamber.loops.ptr,
      chamber.lengths.ptr, chamber.loopCount);
  }

  prepareChamber(triangles: Uint32Array, openings: Uint32Array[]): PreparedChamber {
    const total = openings.reduce((s, o) => s + o.length, 0);
    const loops = new Uint32Array(total);
    let at = 0;
    for (const o of openings) {
      loops.set(o, at);
      at += o.length;
    }
    return {
      tris: this.copyIn(triangles),
      triCount: triangles.length / 3,
      loops: this.copyIn(loops),
      lengths: this.copyIn(new Uint32Array(openings.map((o) => o.length))),
      loopCount: openings.length,
    };
  }
}

export interface PreparedChamber {
  tris: Block;
  triCount: number;
  loops: Block;
  lengths: Block;
  loopCount: number;
}

/** One simulated heart in the module (ck_heart_*). */
export class WasmHeart {
  private readonly handle: Ptr;
  readonly n: number;

  constructor(private readonly mod: CardiokinWasm, private readonly ex: Exports,
              model: HeartModel, anisotropic: boolean) {
    this.n = model.vertexCount;
    const arrays = [model.positions, model.tets, model.fibers, model.masses, model.labels, model.delay];
    this.handle = mod.withArrays(arrays, ([rest, tets, fibers, masses, labels, delay]) =>
      ex.ck_heart_new(rest, model.vertexCount, tets, model.tetCount, fibers, masses, labels, delay,
        anisotropic ? 0 : 1));
    if (this.handle === 0) throw new WasmError(`ck_heart_new: ${mod.lastError()}`);
    if (model.solver.regionRings !== 1) this.setRegionRings(model.solver.regionRings);
    if (model.wallNormals) this.setTransmuralShare(model.solver.transmuralShare, model.wallNormals);
    if (model.vertexMaxContraction) this.setVertexMaxContraction(model.vertexMaxContraction);
    if (model.supports) this.setSupports(model.supports);
  }

  /** Regions of `rings` rings of neighbours (1: the paper's), keeping the state. */
  setRegionRings(rings: number): void {
    this.mod.check(this.ex.ck_heart_set_region_rings(this.handle, rings), "region rings");
  }

  regionRings(): number {
    return this.ex.ck_heart_region_rings(this.handle);
  }

  /** Splits the fibre's expansion at β about the wall normals (3 per vertex), keeping the state. */
  setTransmuralShare(share: number, normals: Float64Array): void {
    const status = this.mod.withArrays([normals],
      ([p]) => this.ex.ck_heart_set_transmural_share(this.handle, share, p));
    this.mod.check(status, "transmural share");
  }

  /** A^mc per vertex in place of the parameters' one (null: that one again). */
  setVertexMaxContraction(values: Float64Array | null): void {
    const status = values === null ? this.ex.ck_heart_set_vertex_max_contraction(this.handle, 0)
      : this.mod.withArrays([values], ([p]) => this.ex.ck_heart_set_vertex_max_contraction(this.handle, p));
    this.mod.check(status, "vertex max contraction");
  }

  transmuralShare(): number {
    return this.ex.ck_heart_transmural_share(this.handle);
  }

  /** Holds the heart by its pericardium and anchors (null lets it float). */
  setSupports(s: Supports | null): void {
    if (s === null) {
      this.mod.check(this.ex.ck_heart_clear_supports(this.handle), "clear supports");
      return;
    }
    const status = this.mod.withArrays([s.surface, s.sliding, s.stiffness, s.anchored, s.placing],
      ([surface, sliding, stiffness, anchored, placing]) => this.ex.ck_heart_set_supports(this.handle, surface,
        s.surface.length / 3, sliding, s.sliding.length, stiffness, anchored, s.anchored.length, s.anchorStiffness,
        placing, s.placing.length));
    this.mod.check(status, "supports");
  }

  setCurve(label: number, curve: CurveSpec): void {
    const status = this.mod.withArrays([new Float64Array(curve.phases), new Float64Array(curve.values)],
      ([p, v]) => this.ex.ck_heart_set_curve(this.handle, label, KIND[curve.kind], p, v, curve.phases.length));
    this.mod.check(status, `curve of label ${label}`);
  }

  setExcluded(label: number, excluded: boolean): void {
    this.mod.check(this.ex.ck_heart_set_excluded(this.handle, label, excluded ? 1 : 0), `exclude label ${label}`);
  }

  setParams(p: SolverParams): void {
    this.mod.check(this.ex.ck_heart_set_params(this.handle, p.maxContraction, p.iterations, p.dt,
      p.damping, p.cycle, p.volumePreservation ? 1 : 0), "parameters");
  }

  setAnisotropic(anisotropic: boolean): void {
    this.mod.check(this.ex.ck_heart_set_weights(this.handle, anisotropic ? 0 : 1), "weights");
  }

  /** Switches the float type of the shape matching, keeping the state. */
  setPrecision(precision: Precision): void {
    this.mod.check(this.ex.ck_heart_set_precision(this.handle, PRECISION_CODES[precision]), "precision");
  }

  precision(): Precision {
    return this.ex.ck_heart_precision(this.handle) === PRECISION_CODES.f64 ? "f64" : "f32";
  }

  step(): void {
    this.mod.check(this.ex.ck_heart_step(this.handle), "step");
  }

  time(): number {
    return this.ex.ck_heart_time(this.handle);
  }

  setTime(t: number): void {
    this.ex.ck_heart_set_time(this.handle, t);
  }

  positionsPtr(): Ptr {
    return this.ex.ck_heart_positions(this.handle);
  }

  /** The current positions (3n), a view valid until the next call into the module. */
  positions(): Float64Array {
    return this.mod.f64View(this.positionsPtr(), 3 * this.n);
  }

  contraction(): Float64Array {
    return this.mod.f64View(this.ex.ck_heart_contraction(this.handle), this.n);
  }

  setForce(vertex: number, f: [number, number, number]): void {
    this.mod.check(this.ex.ck_heart_set_force(this.handle, vertex, f[0], f[1], f[2]), `force on vertex ${vertex}`);
  }

  clearForces(): void {
    this.ex.ck_heart_clear_forces(this.handle);
  }

  reset(): void {
    this.ex.ck_heart_reset(this.handle);
  }

  dispose(): void {
    this.ex.ck_heart_free(this.handle);
  }
}
