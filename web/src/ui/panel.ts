// The side panel: playback, parameters, curve editor, readouts, tools and views.

import type { ColourMode, Controller, Tool } from "../app/controller";
import { CurveEditor } from "../logic/curveEditor";
import { DEFAULT_CURVE_LABEL } from "../wasm/heart";
import type { HeartModel } from "../model/format";
import { button, el, section, select, slider } from "./dom";
import { curveCoords, drawCurve, drawVolumes } from "./charts";

/** The max-contraction slider's top: 0.9, or less where a regional A^mc (scaled with it)
 * would reach 1 first. */
function maxContractionLimit(model: HeartModel): number {
  const own = model.vertexMaxContraction;
  if (own === null || !(model.solver.maxContraction > 0)) return 0.9;
  const top = own.reduce((x, y) => Math.max(x, y), 0);
  return top > 0 ? Math.min(0.9, Math.floor((99 * model.solver.maxContraction) / top) / 100) : 0.9;
}

const CURVE_SAMPLES = 101;

export class Panel {
  private readonly readouts = el("dl", { id: "readouts" });
  private readonly volumeCanvas = el("canvas", { id: "volumes", width: "260", height: "110" });
  private readonly curveCanvas = el("canvas", { id: "curve", width: "260", height: "110" });
  private readonly timeSlider: HTMLInputElement;
  private readonly playButton: HTMLButtonElement;
  private curveLabel = DEFAULT_CURVE_LABEL;
  private editor: CurveEditor;
  private curveValues: Float64Array;
  private dragging = -1;
  private readonly toolButtons = new Map<Tool, HTMLButtonElement>();

  constructor(root: HTMLElement, private readonly app: Controller, onHelp: () => void) {
    this.editor = new CurveEditor(app.curves.get(DEFAULT_CURVE_LABEL)!);
    this.curveValues = this.sampleCurve();
    const p = app.params;
    this.playButton = button("Pause", "play", () => this.togglePlay(), "Play / pause (space)");
    this.timeSlider = el("input", { type: "range", id: "time", min: "0", max: "1", step: "0.001", value: "0" });
    this.timeSlider.addEventListener("input", () => {
      app.setTime(Math.floor(app.time() / p.cycle) * app.params.cycle + Number(this.timeSlider.value) * app.params.cycle);
    });
    const speed = select("Speed", "speed", [["0.25", "¼×"], ["0.5", "½×"], ["1", "1×"], ["2", "2×"]], "1",
      (v) => (app.clock.speed = Number(v)));
    root.append(
      el("h1", {}, "cardiokin ", el("small", {}, app.model.name)),
      section("Beat", el("div", { class: "row" }, this.playButton, this.timeSlider), speed),
      section("Heart",
        slider("Max contraction", "max-contraction", 0, maxContractionLimit(app.model), 0.01, p.maxContraction,
          (v) => app.setParams({ maxContraction: v }), (v) => v.toFixed(2)),
        ...(app.model.wallNormals === null ? [] : [slider("Thickening share β", "transmural-share", 0, 1, 0.05,
          p.transmuralShare, (v) => app.setParams({ transmuralShare: v }), (v) => v.toFixed(2))]),
        slider("Stiffness iterations", "iterations", 1, 30, 1, p.iterations, (v) => app.setParams({ iterations: v })),
        slider("Cycle length (s)", "cycle", 0.4, 2, 0.05, p.cycle, (v) => app.setParams({ cycle: v }), (v) => v.toFixed(2)),
        select("Weights", "weights", [["anisotropic", "anisotropic (fibres)"], ["isotropic", "isotropic"]],
          p.anisotropic ? "anisotropic" : "isotropic", (v) => app.setParams({ anisotropic: v === "anisotropic" }))),
      section("Contraction curve", this.curveSelect(), this.curveCanvas),
      section("Readouts", this.volumeCanvas, this.readouts),
      section("Tools", this.toolRow(),
        el("div", { class: "row" }, button("Flip cut", "flip-cut", () => app.flipCut(), "Keep the other half (f)"),
          button("Clear cut", "clear-cut", () => app.clearCut(), "Undo the cut (x)")),
        slider("Peel depth", "peel", 0, 0.95, 0.01, 0, (v) => app.setPeel(v), (v) => v.toFixed(2))),
      section("View",
        select("Colour", "colour", [["label", "chamber"], ["activation", "activation time"],
          ["contraction", "contraction"], ["strain", "strain"]], "label", (v) => app.setColourMode(v as ColourMode)),
        el("label", { class: "row" }, el("span", {}, "Fibres"), this.fibreBox()),
        el("div", { class: "row" }, button("Reset view", "reset-view", () => app.renderer.resetView(), "(r)"),
          button("Reset heart", "reset-state", () => app.resetState(), "(shift+R)"),
          button("Help", "help-button", onHelp, "(h)"))),
    );
    this.wireCurveEditor();
    this.setTool("orbit");
  }

  private fibreBox(): HTMLInputElement {
    const box = el("input", { type: "checkbox", id: "fibres" });
    box.addEventListener("change", () => (this.app.showFibres = box.checked));
    return box;
  }

  private toolRow(): HTMLElement {
    const row = el("div", { class: "row tools" });
    for (const [tool, text, key] of [["orbit", "Turn", "o"], ["cut", "Cut", "c"], ["drag", "Drag", "d"]] as const) {
      const b = button(text, `tool-${tool}`, () => this.setTool(tool), `(${key})`);
      this.toolButtons.set(tool, b);
      row.append(b);
    }
    return row;
  }

  setTool(tool: Tool): void {
    this.app.tool = tool;
    this.app.renderer.setOrbit(tool !== "cut");
    for (const [t, b] of this.toolButtons) b.classList.toggle("active", t === tool);
  }

  togglePlay(): void {
    this.app.clock.toggle();
    this.playButton.textContent = this.app.clock.playing ? "Pause" : "Play";
  }

  private curveSelect(): HTMLElement {
    const names = this.app.model.labelNames;
    const options: [string, string][] = [...this.app.curves.keys()].map((l) =>
      [String(l), l === DEFAULT_CURVE_LABEL ? "default (all others)" : names.get(l) ?? `label ${l}`]);
    return select("Label", "curve-label", options, String(DEFAULT_CURVE_LABEL), (v) => {
      this.curveLabel = Number(v);
      this.editor = new CurveEditor(this.app.curves.get(this.curveLabel)!);
      this.curveValues = this.sampleCurve();
    });
  }

  private sampleCurve(): Float64Array {
    const phases = Array.from({ length: CURVE_SAMPLES }, (_, i) => i / (CURVE_SAMPLES - 1));
    return this.app.wasm.curveEvalMany(this.editor.spec(), phases);
  }

  private wireCurveEditor(): void {
    const c = this.curveCanvas;
    c.addEventListener("pointerdown", (e) => {
      const [p, v] = curveCoords(c, e.clientX, e.clientY);
      this.dragging = this.editor.hit(p, v, 0.06);
      if (this.dragging >= 0) c.setPointerCapture(e.pointerId);
    });
    c.addEventListener("pointermove", (e) => {
      if (this.dragging < 0) return;
      const [p, v] = curveCoords(c, e.clientX, e.clientY);
      this.editor.move(this.dragging, p, v);
      this.app.setCurve(this.curveLabel, this.editor.spec());
      this.curveValues = this.sampleCurve();
    });
    const end = () => (this.dragging = -1);
    c.addEventListener("pointerup", end);
    c.addEventListener("pointercancel", end);
  }

  /** Refreshes readouts and charts (a few times a second is enough). */
  update(): void {
    const app = this.app;
    const phase = app.phase();
    if (document.activeElement !== this.timeSlider) this.timeSlider.value = phase.toFixed(3);
    drawVolumes(this.volumeCanvas, app.trackers, phase);
    drawCurve(this.curveCanvas, this.editor, this.curveValues, phase);
    const rows: [string, string, string][] = [
      ["time", "Time in cycle", `${(phase * app.params.cycle).toFixed(2)} / ${app.params.cycle.toFixed(2)} s`],
    ];
    for (const name of app.trackers.keys()) {
      const ef = app.ef(name);
      rows.push([`volume-${name}`, `${name} volume`, `${((app.volumes[name] ?? NaN) / 1000).toFixed(1)} mL`]);
      rows.push([`ef-${name}`, `${name} EF`, ef === null ? "…" : `${(100 * ef).toFixed(1)} %`]);
    }
    const w = app.wallThickness();
    if (Number.isFinite(w)) rows.push(["thickness", "LV wall", `${w.toFixed(2)} mm`]);
    rows.push(["fps", "Frame rate (drawn)", `${app.fps.toFixed(0)} fps`]);
    rows.push(["solver", "Solver", app.solver.where === "worker" ? "in a worker" : "on the page"]);
    rows.push(["sim-ms", "Simulation", `${app.simMs.toFixed(2)} ms/frame`]);
    this.readouts.replaceChildren(...rows.flatMap(([id, k, v]) => [el("dt", {}, k), el("dd", { id }, v)]));
  }
}
