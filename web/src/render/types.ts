// The renderer behind a small interface, so the controller and its tests need no WebGL.

import type { Plane, Vec3 } from "../logic/plane";

/** Non-indexed triangles (or line segments) whose count changes from frame to frame. */
export interface Soup {
  positions: Float32Array; // 3 per point
  colours: Float32Array | null; // 3 per point, or null for the part's flat colour
  count: number; // points in use
}

export interface Frame {
  positions: Float32Array; // 3n, the heart's current vertices
  colours: Float32Array | null; // 3n, when they changed since the last frame
  /** The peeled layer replacing the outer surface, or null to show the whole surface. */
  layer: Soup | null;
  layerVertices: Uint32Array | null; // model vertex behind each layer point (for picking)
  cap: Soup | null; // the cut's cross-section
  fibres: Soup | null; // line segments
  clip: Plane | null; // the cut: everything with n·x < d is hidden
  marker: Vec3 | null; // the grabbed point
  pullTarget: Vec3 | null;
}

export interface Pick {
  point: Vec3;
  vertex: number; // the model vertex nearest to the point
}

export interface Ray {
  origin: Vec3;
  dir: Vec3; // unit
}

export interface Renderer {
  /** Vertex ids of the boundary triangles (3 per triangle), set once per model. */
  setModel(boundary: Uint32Array, vertexCount: number, centre: Vec3, radius: number,
           axis: Vec3): void;
  draw(frame: Frame): void;
  /** The heart surface under normalised device coordinates (−1..1), or null. */
  pick(ndcX: number, ndcY: number): Pick | null;
  ray(ndcX: number, ndcY: number): Ray;
  viewDirection(): Vec3;
  /** Normalised device coordinates (−1..1) of a world point. */
  project(p: Vec3): [number, number];
  resetView(): void;
  /** Turns the camera about the view's centre by angle (rad) towards the side `towards`. */
  turn(towards: Vec3, angle: number): void;
  /** Enables the mouse/touch orbit (off while a tool owns the pointer). */
  setOrbit(enabled: boolean): void;
  /** Drawing resolution as a fraction of the display's (1 = full). */
  scale(): number;
  setScale(scale: number): void;
  /** Whether the view moved (orbit, turn, resize, scale) since the last draw. */
  viewChanged(): boolean;
  /** Triangles drawn in the last frame (surface or layer, cap), for the test hook. */
  drawnTriangles(): number;
  canvas(): HTMLCanvasElement;
}
