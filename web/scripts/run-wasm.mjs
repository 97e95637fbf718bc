#!/usr/bin/env node
// Runs the wasm Heart (crates/wasm) on a model folder (docs/web.md) under Node, with no
// browser: the agreement test against the native core and the wasm ms/frame benchmark.
//
//   node web/scripts/run-wasm.mjs --wasm cardiokin.wasm --model DIR --frames K
//        [--out FILE] [--iterations M] [--warmup W] [--precision f32|f64]
//
// --precision picks the float type of the shape matching (a heart starts in f32).
// Prints JSON {vertices, frames, ms_per_frame (median), ms_fastest, times, volumes_mm3: {chamber: [...]}} (the
// state before the first frame is entry 0 of times and volumes); with --out, writes the
// positions after each frame as float64 (frames × n × 3, little-endian). --warmup W steps W
// frames and resets first: V8 runs new wasm on its baseline compiler until the optimised
// code is ready, so timings need a warm-up (~20 frames) to show the steady state.
import { readFileSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { performance } from "node:perf_hooks";

function parseArgs(argv) {
  const args = { frames: 10, warmup: 0 };
  for (let i = 0; i < argv.length; i += 2) {
    const key = argv[i].replace(/^--/, "");
    args[key] = argv[i + 1];
  }
  for (const key of ["wasm", "model"]) {
    if (!args[key]) throw new Error(`--${key} is required`);
  }
  return args;
}

const DTYPES = { float64: Float64Array, float32: Float32Array, uint32: Uint32Array, uint8: Uint8Array };

function readModel(folder) {
  const meta = JSON.parse(readFileSync(join(folder, "model.json"), "utf8"));
  const bin = readFileSync(join(folder, "model.bin"));
  const buffer = bin.buffer.slice(bin.byteOffset, bin.byteOffset + bin.byteLength);
  const arrays = {};
  for (const [name, a] of Object.entries(meta.arrays)) {
    const count = a.shape.reduce((p, s) => p * s, 1);
    arrays[name] = new DTYPES[a.dtype](buffer, a.offset, count);
  }
  return { meta, arrays };
}

class Module {
  constructor(instance) {
    this.x = instance.exports;
  }
  get memory() {
    return this.x.memory.buffer;
  }
  error() {
    const bytes = new Uint8Array(this.memory, this.x.ck_error_ptr(), this.x.ck_error_len());
    return new TextDecoder().decode(bytes);
  }
  check(status, what) {
    if (status !== 0) throw new Error(`${what}: ${this.error()}`);
  }
  // Copies a typed array into module memory; the caller frees it.
  put(array) {
    const ptr = this.x.ck_alloc(array.byteLength);
    if (ptr === 0) throw new Error(`ck_alloc: ${this.error()}`);
    new Uint8Array(this.memory, ptr, array.byteLength).set(new Uint8Array(array.buffer, array.byteOffset, array.byteLength));
    return { ptr, bytes: array.byteLength };
  }
  free(block) {
    this.x.ck_free(block.ptr, block.bytes);
  }
}

function curveCodes(curve) {
  return { kind: curve.kind === "smooth" ? 1 : 0, phases: Float64Array.from(curve.phases), values: Float64Array.from(curve.values) };
}

function setCurve(mod, h, label, curve) {
  const c = curveCodes(curve);
  const p = mod.put(c.phases);
  const v = mod.put(c.values);
  mod.check(mod.x.ck_heart_set_curve(h, label, c.kind, p.ptr, v.ptr, c.phases.length), `curve of label ${label}`);
  mod.free(p);
  mod.free(v);
}

const PRECISIONS = { f32: 0, f64: 1 };

function newHeart(mod, model, iterations, precision) {
  const { meta, arrays: a } = model;
  const blocks = ["positions", "tets", "fibers", "masses", "labels", "delay"].map((k) => mod.put(a[k]));
  const [rest, tets, fibers, masses, labels, delay] = blocks.map((b) => b.ptr);
  const weights = meta.solver.weights === "isotropic" ? 1 : 0;
  const h = mod.x.ck_heart_new(rest, meta.vertices, tets, meta.tets, fibers, masses, labels, delay, weights);
  blocks.forEach((b) => mod.free(b));
  if (h === 0) throw new Error(`ck_heart_new: ${mod.error()}`);
  const rings = meta.solver.region_rings ?? 1;
  if (rings !== 1) mod.check(mod.x.ck_heart_set_region_rings(h, rings), "region rings");
  if (a.vertex_max_contraction) {
    const amc = mod.put(a.vertex_max_contraction);
    mod.check(mod.x.ck_heart_set_vertex_max_contraction(h, amc.ptr), "vertex max contraction");
    mod.free(amc);
  }
  const share = meta.solver.transmural_share ?? 0.5;
  if (share !== 0.5) {
    const normals = mod.put(a.wall_normal);
    mod.check(mod.x.ck_heart_set_transmural_share(h, share, normals.ptr), "transmural share");
    mod.free(normals);
  }
  if (precision !== undefined) {
    if (!(precision in PRECISIONS)) throw new Error(`--precision must be f32 or f64, got ${precision}`);
    mod.check(mod.x.ck_heart_set_precision(h, PRECISIONS[precision]), "precision");
  }
  const t = meta.timing;
  setCurve(mod, h, 255, t.default_curve);
  for (const [label, curve] of Object.entries(t.curves)) setCurve(mod, h, Number(label), curve);
  for (const label of t.excluded_labels) mod.check(mod.x.ck_heart_set_excluded(h, label, 1), `excluded ${label}`);
  const s = meta.solver;
  const m = iterations ?? s.stiffness_iterations;
  mod.check(mod.x.ck_heart_set_params(h, s.max_contraction, m, s.dt_s, s.damping, t.cycle_s, s.volume_preservation ? 1 : 0), "params");
  const held = meta.boundary ?? { pericardium: false };
  if (held.pericardium) {
    const [surface, sliding, stiffness, anchored] = [held.surface, held.sliding, held.stiffness, held.anchored].map((k) => a[k]);
    const placing = held.placing ? a[held.placing] : new Uint32Array(0);
    const blocks = [surface, sliding, stiffness, anchored, placing].map((x) => mod.put(x));
    const [sp, lp, kp, ap, pp] = blocks.map((b) => b.ptr);
    mod.check(mod.x.ck_heart_set_supports(h, sp, surface.length / 3, lp, sliding.length, kp, ap, anchored.length,
      held.anchor_stiffness, pp, placing.length), "supports");
    blocks.forEach((b) => mod.free(b));
  }
  return h;
}

function chamberVolumes(mod, model) {
  const out = {};
  for (const [name, c] of Object.entries(model.meta.chambers)) {
    const tris = mod.put(model.arrays[c.triangles]);
    const loops = c.openings.map((o) => model.arrays[o]);
    const flat = new Uint32Array(loops.reduce((s, l) => s + l.length, 0));
    let at = 0;
    for (const l of loops) {
      flat.set(l, at);
      at += l.length;
    }
    const lp = mod.put(flat);
    const lens = mod.put(Uint32Array.from(loops.map((l) => l.length)));
    out[name] = { tris, k: model.arrays[c.triangles].length / 3, lp, lens, n: loops.length };
  }
  return out;
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const { instance } = await WebAssembly.instantiate(readFileSync(args.wasm), {});
  const mod = new Module(instance);
  const model = readModel(args.model);
  const n = model.meta.vertices;
  const frames = Number(args.frames);
  const h = newHeart(mod, model, args.iterations === undefined ? undefined : Number(args.iterations), args.precision);
  const chambers = chamberVolumes(mod, model);
  const volumes = Object.fromEntries(Object.keys(chambers).map((c) => [c, []]));
  const times = [];
  const record = () => {
    const x = mod.x.ck_heart_positions(h);
    times.push(mod.x.ck_heart_time(h));
    for (const [name, c] of Object.entries(chambers)) {
      volumes[name].push(mod.x.ck_cavity_volume(x, c.tris.ptr, c.k, c.lp.ptr, c.lens.ptr, c.n));
    }
    return x;
  };
  for (let i = 0; i < Number(args.warmup); i++) mod.check(mod.x.ck_heart_step(h), "warm-up step");
  if (Number(args.warmup) > 0) mod.check(mod.x.ck_heart_reset(h), "reset");
  const out = args.out ? new Float64Array(frames * n * 3) : null;
  const ms = [];
  record();
  for (let f = 0; f < frames; f++) {
    const start = performance.now();
    mod.check(mod.x.ck_heart_step(h), `frame ${f + 1}`);
    ms.push(performance.now() - start);
    const x = record();
    if (out) out.set(new Float64Array(mod.memory, x, n * 3), f * n * 3);
  }
  if (out) writeFileSync(args.out, Buffer.from(out.buffer));
  ms.sort((a, b) => a - b);
  const median = ms.length ? ms[Math.floor(ms.length / 2)] : NaN;
  const fastest = ms.length ? ms[0] : NaN;
  console.log(JSON.stringify({ vertices: n, frames, ms_per_frame: median, ms_fastest: fastest, times, volumes_mm3: volumes }));
  mod.x.ck_heart_free(h);
}

main().catch((err) => {
  console.error(`run-wasm: ${err.message}`);
  process.exit(1);
});
