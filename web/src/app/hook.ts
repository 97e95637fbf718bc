// window.cardiokin: a small test and scripting hook, so end-to-end tests and the benchmark
// can read the state and drive the tools without guessing from pixels.

import type { ColourMode, Controller, Params, Tool } from "./controller";
import type { Vec3 } from "../logic/plane";

export interface ViewerState {
  ready: boolean;
  model: { name: string; vertices: number; tets: number };
  time: number;
  phase: number;
  frame: number;
  steps: number;
  /** How often the drawn heart changed (solver reports taken in). */
  updates: number;
  /** Where the solver runs: "worker" (the default) or "page". */
  solver: "worker" | "page";
  playing: boolean;
  params: Params;
  volumes: Record<string, number>;
  ef: Record<string, number | null>;
  thickness: number;
  fps: number;
  simMs: number;
  drawMs: number;
  firstFrameMs: number | null;
  renderScale: number;
  positionsChecksum: number;
  drawnTriangles: number;
  capTriangles: number;
  layerTriangles: number;
  tool: Tool;
  cut: boolean;
  grabbed: number | null;
}

export interface ViewerHook {
  state(): ViewerState;
  setParam<K extends keyof Params>(name: K, value: Params[K]): void;
  /** Runs exactly `steps` solver frames; resolves once the page shows their result. */
  advance(steps: number): Promise<void>;
  play(playing: boolean): void;
  setTool(tool: Tool): void;
  cut(x0: number, y0: number, x1: number, y1: number): boolean;
  clearCut(): void;
  grab(x: number, y: number): number | null;
  pull(x: number, y: number): void;
  release(): void;
  vertex(i: number): Vec3;
  centroid(): Vec3;
  shapeChange(v: number): number;
  /** Client (CSS pixel) coordinates of vertex i on the page. */
  screenOf(i: number): [number, number];
  setPeel(depth: number): void;
  setColour(mode: ColourMode): void;
  setFibres(show: boolean): void;
  /** Draws on the next display frame though nothing changed. */
  redraw(): void;
  /** Draws every display frame even when nothing changed (the benchmark's drawing-only rate). */
  setDrawEveryFrame(on: boolean): void;
  reset(): void;
}

export function makeHook(app: Controller, firstFrame: () => number | null,
                         setTool: (t: Tool) => void, play: (p: boolean) => void): ViewerHook {
  return {
    state: () => ({
      ready: true,
      model: { name: app.model.name, vertices: app.model.vertexCount, tets: app.model.tetCount },
      time: app.time(),
      phase: app.phase(),
      frame: app.frames,
      steps: app.steps,
      updates: app.updates,
      solver: app.solver.where,
      playing: app.clock.playing,
      params: { ...app.params },
      volumes: { ...app.volumes },
      ef: Object.fromEntries([...app.trackers.keys()].map((k) => [k, app.ef(k)])),
      thickness: app.wallThickness(),
      fps: app.fps,
      simMs: app.simMs,
      drawMs: app.drawMs,
      firstFrameMs: firstFrame(),
      renderScale: app.renderer.scale(),
      positionsChecksum: app.positionsChecksum(),
      drawnTriangles: app.renderer.drawnTriangles(),
      capTriangles: app.capTriangles(),
      layerTriangles: app.layerTriangles(),
      tool: app.tool,
      cut: app.cutPlane !== null,
      grabbed: app.grabbed(),
    }),
    setParam: (name, value) => app.setParams({ [name]: value } as Partial<Params>),
    advance: (steps) => app.advance(steps),
    play,
    setTool,
    cut: (x0, y0, x1, y1) => app.cut(x0, y0, x1, y1),
    clearCut: () => app.clearCut(),
    grab: (x, y) => (app.grabAt(x, y) ? app.grabbed() : null),
    pull: (x, y) => app.pullTo(x, y),
    release: () => app.release(),
    vertex: (i) => app.vertex(i),
    centroid: () => app.centroid(),
    shapeChange: (v) => app.shapeChange(v),
    screenOf: (i) => {
      const [x, y] = app.renderer.project(app.vertex(i));
      const r = app.renderer.canvas().getBoundingClientRect();
      return [r.left + ((x + 1) / 2) * r.width, r.top + ((1 - y) / 2) * r.height];
    },
    setPeel: (d) => app.setPeel(d),
    setColour: (m) => app.setColourMode(m),
    setFibres: (s) => (app.showFibres = s),
    setDrawEveryFrame: (on) => (app.drawEveryFrame = on),
    redraw: () => app.invalidate(),
    reset: () => app.resetState(),
  };
}
