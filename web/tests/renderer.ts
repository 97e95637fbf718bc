// A renderer for the headless tests: it records every frame drawn and picks what a test sets.

import type { Frame, Pick, Ray, Renderer } from "../src/render/types";
import type { Vec3 } from "../src/logic/plane";

/** Looks along −z from z = 100 with an orthographic view of the square −1..1 → 0..10 mm. */
export class RecordingRenderer implements Renderer {
  frames: Frame[] = [];
  picked: Pick | null = null;
  private s = 1;
  setModel(): void {}
  draw(frame: Frame): void {
    this.frames.push({ ...frame, cap: frame.cap && { ...frame.cap } });
  }
  pick(): Pick | null {
    return this.picked;
  }
  ray(x: number, y: number): Ray {
    return { origin: [5 + 5 * x, 5 + 5 * y, 100], dir: [0, 0, -1] };
  }
  viewDirection(): Vec3 {
    return [0, 0, -1];
  }
  project(p: Vec3): [number, number] {
    return [(p[0] - 5) / 5, (p[1] - 5) / 5];
  }
  resetView(): void {}
  turn(): void {}
  setOrbit(): void {}
  scale(): number {
    return this.s;
  }
  setScale(s: number): void {
    this.s = s;
  }
  viewChanged(): boolean {
    return false;
  }
  drawnTriangles(): number {
    return 0;
  }
  canvas(): HTMLCanvasElement {
    throw new Error("no canvas in the headless tests");
  }
}
