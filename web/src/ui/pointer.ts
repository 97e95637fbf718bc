// Mouse and touch on the 3D view (pointer events): strokes for the cut, grab-and-pull for
// the drag; the orbit controls get the pointer otherwise. Listeners run in the capture
// phase on the view's container, before the orbit controls see the event.

import type { Controller } from "../app/controller";

export function ndc(canvas: HTMLCanvasElement, clientX: number, clientY: number): [number, number] {
  const r = canvas.getBoundingClientRect();
  return [((clientX - r.left) / r.width) * 2 - 1, -(((clientY - r.top) / r.height) * 2 - 1)];
}

/** Minimum stroke length in CSS pixels for a cut (shorter is taken as a click). */
const MIN_STROKE = 8;

export function wirePointer(container: HTMLElement, overlay: HTMLCanvasElement, app: Controller): void {
  const canvas = app.renderer.canvas();
  let stroke: { id: number; x0: number; y0: number; x1: number; y1: number } | null = null;
  let dragId: number | null = null;

  // Hidden when idle: a transparent layer over the view costs compositing every frame.
  overlay.hidden = true;
  const drawStroke = () => {
    overlay.hidden = stroke === null;
    if (!stroke) return;
    const r = overlay.getBoundingClientRect();
    overlay.width = r.width;
    overlay.height = r.height;
    const ctx = overlay.getContext("2d") as CanvasRenderingContext2D;
    ctx.clearRect(0, 0, overlay.width, overlay.height);
    ctx.strokeStyle = "#ffef70";
    ctx.lineWidth = 2;
    ctx.setLineDash([6, 4]);
    ctx.beginPath();
    ctx.moveTo(stroke.x0 - r.left, stroke.y0 - r.top);
    ctx.lineTo(stroke.x1 - r.left, stroke.y1 - r.top);
    ctx.stroke();
  };

  container.addEventListener("pointerdown", (e) => {
    if (e.target !== canvas) return;
    if (app.tool === "cut") {
      stroke = { id: e.pointerId, x0: e.clientX, y0: e.clientY, x1: e.clientX, y1: e.clientY };
      canvas.setPointerCapture(e.pointerId);
      e.preventDefault();
    } else if (app.tool === "drag") {
      const [x, y] = ndc(canvas, e.clientX, e.clientY);
      if (app.grabAt(x, y)) {
        dragId = e.pointerId;
        app.renderer.setOrbit(false);
        canvas.setPointerCapture(e.pointerId);
        e.preventDefault();
      }
    }
  }, { capture: true });

  container.addEventListener("pointermove", (e) => {
    if (stroke && e.pointerId === stroke.id) {
      stroke.x1 = e.clientX;
      stroke.y1 = e.clientY;
      drawStroke();
    } else if (dragId === e.pointerId) {
      const [x, y] = ndc(canvas, e.clientX, e.clientY);
      app.pullTo(x, y);
    }
  }, { capture: true });

  const end = (e: PointerEvent) => {
    if (stroke && e.pointerId === stroke.id) {
      const s = stroke;
      stroke = null;
      drawStroke();
      if (Math.hypot(s.x1 - s.x0, s.y1 - s.y0) >= MIN_STROKE) {
        const [x0, y0] = ndc(canvas, s.x0, s.y0);
        const [x1, y1] = ndc(canvas, s.x1, s.y1);
        app.cut(x0, y0, x1, y1);
      }
    } else if (dragId === e.pointerId) {
      dragId = null;
      app.release();
      app.renderer.setOrbit(true);
    }
  };
  container.addEventListener("pointerup", end, { capture: true });
  container.addEventListener("pointercancel", end, { capture: true });
}
