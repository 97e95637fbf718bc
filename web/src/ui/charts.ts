// 2D canvas drawings: the chamber volume curves over the cycle and the curve editor.

import type { VolumeTracker } from "../logic/volumes";
import { CurveEditor } from "../logic/curveEditor";

const CHAMBER_COLOURS: Record<string, string> = { LV: "#e05555", RV: "#5a82e0", LA: "#eea050", RA: "#5bbfa0" };

function prepare(canvas: HTMLCanvasElement): CanvasRenderingContext2D {
  const ctx = canvas.getContext("2d") as CanvasRenderingContext2D;
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  ctx.strokeStyle = "#3a404c";
  ctx.strokeRect(0.5, 0.5, canvas.width - 1, canvas.height - 1);
  return ctx;
}

/** Volume (mL) against phase: the last full cycle solid, the cycle in progress dashed. */
export function drawVolumes(canvas: HTMLCanvasElement, trackers: Map<string, VolumeTracker>, phase: number): void {
  const ctx = prepare(canvas);
  const w = canvas.width;
  const h = canvas.height;
  let hi = 1;
  for (const t of trackers.values()) for (const [, v] of [...t.last, ...t.current]) hi = Math.max(hi, v);
  hi *= 1.1;
  const x = (p: number) => p * w;
  const y = (v: number) => h - (v / hi) * (h - 14);
  for (const [name, t] of trackers) {
    ctx.strokeStyle = CHAMBER_COLOURS[name] ?? "#ccc";
    const passes: [[number, number][], number[]][] = [[t.last, []], [t.current, [4, 3]]];
    for (const [samples, dash] of passes) {
      ctx.setLineDash(dash);
      ctx.beginPath();
      samples.forEach(([p, v], i) => (i ? ctx.lineTo(x(p), y(v)) : ctx.moveTo(x(p), y(v))));
      ctx.stroke();
    }
  }
  ctx.setLineDash([]);
  ctx.strokeStyle = "#888";
  ctx.beginPath();
  ctx.moveTo(x(phase), 0);
  ctx.lineTo(x(phase), h);
  ctx.stroke();
  ctx.fillStyle = "#aab";
  ctx.font = "10px sans-serif";
  ctx.fillText(`${(hi / 1000).toFixed(0)} mL`, 3, 10);
}

/** The curve (sampled through the core's evaluation), its control points, the time. */
export function drawCurve(canvas: HTMLCanvasElement, editor: CurveEditor, values: ArrayLike<number>,
                          phase: number): void {
  const ctx = prepare(canvas);
  const w = canvas.width;
  const h = canvas.height;
  const pad = 6;
  const x = (p: number) => pad + p * (w - 2 * pad);
  const y = (v: number) => h - pad - v * (h - 2 * pad);
  ctx.strokeStyle = "#e0c060";
  ctx.beginPath();
  for (let i = 0; i < values.length; i++) {
    const p = i / (values.length - 1);
    if (i) ctx.lineTo(x(p), y(values[i]));
    else ctx.moveTo(x(p), y(values[i]));
  }
  ctx.stroke();
  ctx.fillStyle = "#fff";
  for (let i = 0; i < editor.phases.length; i++) {
    ctx.beginPath();
    ctx.arc(x(editor.phases[i]), y(editor.values[i]), 4, 0, 2 * Math.PI);
    ctx.fill();
  }
  ctx.strokeStyle = "#888";
  ctx.beginPath();
  ctx.moveTo(x(phase), 0);
  ctx.lineTo(x(phase), h);
  ctx.stroke();
}

/** Canvas pixel → unit (phase, value) of the curve editor's plot. */
export function curveCoords(canvas: HTMLCanvasElement, clientX: number, clientY: number): [number, number] {
  const r = canvas.getBoundingClientRect();
  const pad = 6 * (r.width / canvas.width);
  return [(clientX - r.left - pad) / (r.width - 2 * pad), 1 - (clientY - r.top - pad) / (r.height - 2 * pad)];
}
