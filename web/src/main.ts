// Boots the page: the model (./model/model.json or ?model=URL) and cardiokin.wasm, the
// solver (in a Web Worker; ?solver=page keeps it on the page), then the renderer, the panel
// and the frame loop.

import { fetchModel } from "./model/format";
import { CardiokinWasm } from "./wasm/heart";
import { ThreeRenderer } from "./render/three";
import { Controller } from "./app/controller";
import { initialParams } from "./app/solver";
import { startSolver } from "./app/workerHost";
import { makeHook, ViewerHook } from "./app/hook";
import { Panel } from "./ui/panel";
import { wirePointer } from "./ui/pointer";
import { wireKeys } from "./ui/keys";
import { helpOverlay } from "./ui/help";

declare global {
  interface Window {
    cardiokin?: ViewerHook;
    cardiokinError?: string;
  }
}

const READOUT_MS = 200;

function byId(id: string): HTMLElement {
  const e = document.getElementById(id);
  if (!e) throw new Error(`the page lacks #${id}`);
  return e;
}

async function boot(): Promise<void> {
  const status = byId("status");
  const query = new URLSearchParams(location.search);
  const modelUrl = query.get("model") ?? "./model/model.json";
  status.textContent = `Loading ${modelUrl} …`;
  const [module, model] = await Promise.all([CardiokinWasm.compile("./cardiokin.wasm"), fetchModel(modelUrl)]);
  const wasm = await CardiokinWasm.load(module);
  const where = query.get("solver") === "page" ? "page" : "worker";
  const { host, notice } = await startSolver(module, wasm, model, initialParams(model), where);
  if (notice) console.warn(`cardiokin: ${notice}`);
  const view = byId("view");
  const renderer = new ThreeRenderer(view);
  const overlay = document.createElement("canvas");
  overlay.id = "stroke";
  view.append(overlay);
  const app = new Controller(wasm, model, renderer, host);
  const help = byId("help");
  const toggleHelp = (show?: boolean) => (help.hidden = !(show ?? help.hidden));
  helpOverlay(help, () => toggleHelp(false));
  const panel = new Panel(byId("panel"), app, () => toggleHelp());
  wirePointer(view, overlay, app);
  // Input may change what is drawn (the tools, the panel, the keys): redraw after it.
  for (const type of ["pointerdown", "pointermove", "pointerup", "wheel", "keydown", "input"]) {
    window.addEventListener(type, () => app.invalidate(), { capture: true, passive: true });
  }
  wireKeys(app, panel, toggleHelp);
  let firstFrame: number | null = null;
  window.cardiokin = makeHook(app, () => firstFrame, (t) => panel.setTool(t), (p) => {
    if (app.clock.playing !== p) panel.togglePlay();
  });
  status.textContent = notice ?? "";
  let lastReadout = -Infinity;
  const loop = (now: number) => {
    try {
      app.tick(now);
    } catch (err) {
      fail(err);
      return;
    }
    firstFrame ??= performance.now();
    if (now - lastReadout > READOUT_MS) {
      panel.update();
      lastReadout = now;
    }
    requestAnimationFrame(loop);
  };
  requestAnimationFrame(loop);
}

function fail(err: unknown): void {
  const message = err instanceof Error ? err.message : String(err);
  window.cardiokinError = message;
  const status = document.getElementById("status");
  if (status) status.textContent = `cardiokin: ${message}`;
  console.error(err);
}

boot().catch(fail);
