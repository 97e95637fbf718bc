#!/usr/bin/env node
// The browser benchmark (`npm run bench`): in headless Chromium, for the four-chamber heart
// at resolutions A, B and C, with the solver in its Web Worker (the page's default) and on
// the page (?solver=page): the time to the first frame, the wasm simulation ms/frame (one
// thread, M = 10), frames drawn per second while it beats, how often the drawn heart
// changes (heart updates per second: with the solver in a worker the page may draw the
// same heart twice), and drawing alone (paused). Prints a table and writes
// ../out/web_bench.json, whose rows carry the columns of `cardiokin bench --json` (mesh,
// backend, precision, isa, ratio: the wasm ms/frame over the native reference's on the same
// model, measured in the same run).
import { execFileSync } from "node:child_process";
import { existsSync, mkdirSync, writeFileSync } from "node:fs";
import { cpus, loadavg } from "node:os";
import { fileURLToPath } from "node:url";
import { chromium } from "@playwright/test";
import { serve } from "../e2e/serve.mjs";
import { CHROMIUM, CHROMIUM_ARGS } from "../e2e/chromium.mjs";

const root = (p) => fileURLToPath(new URL(`../../${p}`, import.meta.url));
const APP = root("python/cardiokin/viewer/app");
const CARDIOKIN = root(".venv/bin/cardiokin");
const PYTHON = root(".venv/bin/python");
const NATIVE = fileURLToPath(new URL("./native_frame.py", import.meta.url));
const OUT = root("out");
const MODELS = root("out/web_bench_models");
const RESOLUTIONS = (process.env.CARDIOKIN_BENCH_MODELS ?? "A,B,C").split(",");
const SIM_FRAMES = Number(process.env.CARDIOKIN_BENCH_FRAMES ?? 60);
const SOLVERS = (process.env.CARDIOKIN_BENCH_SOLVERS ?? "worker,page").split(",");
const FPS_SECONDS = Number(process.env.CARDIOKIN_BENCH_SECONDS ?? 5);
const [W, H] = (process.env.CARDIOKIN_BENCH_VIEWPORT ?? "1280x800").split("x").map(Number);
const VIEWPORT = { width: W, height: H };

function exportModel(resolution) {
  const dir = `${MODELS}/${resolution}`;
  const toml = `${MODELS}/heart_${resolution}.toml`;
  mkdirSync(MODELS, { recursive: true });
  writeFileSync(toml, `[model]\nbuiltin = "four-chamber"\nresolution = "${resolution}"\n`);
  execFileSync(CARDIOKIN, ["export-web", dir, "--model", toml, "--model-only"], { stdio: ["ignore", "ignore", "inherit"] });
  return `${resolution}/model/model.json`;
}

async function measure(browser, url) {
  const page = await browser.newPage({ viewport: VIEWPORT });
  const errors = [];
  page.on("pageerror", (e) => errors.push(e.message));
  const opened = Date.now();
  await page.goto(url);
  await page.waitForFunction(() => window.cardiokinError || window.cardiokin?.state().firstFrameMs != null,
    null, { timeout: 60_000 });
  const failure = await page.evaluate(() => window.cardiokinError ?? null);
  if (failure) throw new Error(`${url}: ${failure}`);
  const firstFrameMs = await page.evaluate(() => window.cardiokin.state().firstFrameMs);
  const wallFirstFrameMs = Date.now() - opened;
  const sim = await page.evaluate(async (frames) => {
    const ck = window.cardiokin;
    ck.play(false);
    ck.setParam("iterations", 10);
    await ck.advance(5); // warm-up: JIT and caches
    const t0 = performance.now();
    await ck.advance(frames);
    return (performance.now() - t0) / frames;
  }, SIM_FRAMES);
  // Rendering alone (paused: the frame loop draws, the solver does not run).
  // Frames drawn and heart updates per second over a window after half a second of settling.
  const rateOver = (seconds) => page.evaluate(async (s) => {
    const ck = window.cardiokin;
    await new Promise((r) => setTimeout(r, 500));
    const a = ck.state();
    const t0 = performance.now();
    await new Promise((r) => setTimeout(r, 1000 * s));
    const b = ck.state();
    const wall = (performance.now() - t0) / 1000;
    return { fps: (b.frame - a.frame) / wall, updates: (b.updates - a.updates) / wall };
  }, seconds);
  // Drawing alone: paused, redrawn every display frame though nothing changes.
  await page.evaluate(() => window.cardiokin.setDrawEveryFrame(true));
  const renderFps = (await rateOver(FPS_SECONDS / 2)).fps;
  await page.evaluate(() => {
    window.cardiokin.setDrawEveryFrame(false);
    window.cardiokin.play(true);
  });
  const t0 = await page.evaluate(() => window.cardiokin.state().time);
  const beat = await rateOver(FPS_SECONDS);
  const s = await page.evaluate(() => window.cardiokin.state());
  const simRate = (s.time - t0) / (FPS_SECONDS + 0.5); // simulated s per wall-clock s
  await page.close();
  return {
    model: s.model.name, vertices: s.model.vertices, tets: s.model.tets, solver: s.solver,
    first_frame_ms: Math.round(firstFrameMs), first_frame_wall_ms: wallFirstFrameMs,
    wasm_sim_ms_per_frame: sim, fps_beating: beat.fps, heart_updates_per_s: beat.updates,
    fps_render_only: renderFps,
    real_time_fraction: simRate, render_scale: s.renderScale, triangles: s.drawnTriangles, errors,
  };
}

/** The same frame in the native core (one thread), run after the browser is closed. */
function native(resolution) {
  const out = execFileSync(PYTHON, [NATIVE, `${MODELS}/${resolution}/model`, String(Math.max(5, SIM_FRAMES / 3))],
    { encoding: "utf8" });
  return JSON.parse(out);
}

async function main() {
  if (!existsSync(`${APP}/index.html`)) throw new Error(`${APP} is not built: run make web-app`);
  const urls = Object.fromEntries(RESOLUTIONS.map((r) => [r, exportModel(r)]));
  const server = await serve([APP, MODELS]);
  const browser = await chromium.launch({ executablePath: CHROMIUM, args: CHROMIUM_ARGS });
  const rows = [];
  try {
    for (const r of RESOLUTIONS) {
      for (const solver of SOLVERS) {
        const row = { resolution: r, ...(await measure(browser, `${server.url}?model=${urls[r]}&solver=${solver}`)) };
        if (row.solver !== solver) throw new Error(`asked for the solver on the ${solver}, got ${row.solver}`);
        rows.push(row);
        process.stderr.write(`measured ${r} (solver: ${solver}): ${row.vertices} vertices\n`);
      }
    }
  } finally {
    await browser.close();
    await server.close();
  }
  const references = Object.fromEntries(RESOLUTIONS.map((r) => [r, native(r)]));
  for (const row of rows) {
    const reference = references[row.resolution];
    row.native_ms_per_frame = reference.native_ms_per_frame;
    row.wasm_over_native = row.wasm_sim_ms_per_frame / row.native_ms_per_frame;
    Object.assign(row, { mesh: `heart-${row.resolution}`, backend: "wasm", precision: reference.precision,
      isa: reference.wasm_isa, threads: 1, ratio: row.wasm_over_native });
  }
  const f = (v, d = 1) => (Number.isFinite(v) ? v.toFixed(d) : "-");
  console.log("model            vertices    tets  solver  first frame  wasm ms/frame (M=10)  native ms/frame  " +
    "wasm/native  fps beating  heart updates/s  fps render only  real time");
  for (const r of rows) {
    console.log(`${`four-chamber ${r.resolution}`.padEnd(16)} ${String(r.vertices).padStart(8)} ${String(r.tets).padStart(7)} ` +
      `${r.solver.padStart(7)} ${`${r.first_frame_ms} ms`.padStart(12)} ${f(r.wasm_sim_ms_per_frame, 2).padStart(21)} ` +
      `${f(r.native_ms_per_frame, 2).padStart(16)} ${f(r.wasm_over_native, 2).padStart(12)} ${f(r.fps_beating).padStart(12)} ` +
      `${f(r.heart_updates_per_s).padStart(16)} ${f(r.fps_render_only).padStart(16)} ` +
      `${`${f(100 * r.real_time_fraction, 0)} %`.padStart(10)}`);
  }
  const report = {
    browser: CHROMIUM, viewport: VIEWPORT, renderer: "WebGL2 on SwiftShader (CPU)", cpus: cpus().length,
    load_average: loadavg(), sim_frames: SIM_FRAMES, fps_seconds: FPS_SECONDS, rows,
  };
  mkdirSync(OUT, { recursive: true });
  writeFileSync(`${OUT}/web_bench.json`, JSON.stringify(report, null, 2) + "\n");
  console.log(`wrote ${OUT}/web_bench.json (load average ${loadavg().map((v) => v.toFixed(1)).join(" ")})`);
}

main().catch((e) => {
  console.error(`bench: ${e.message}`);
  process.exit(1);
});
