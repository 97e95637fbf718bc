// The cutting plane from a stroke on the screen: the plane through the eye (or, for an
// orthographic view, containing the view direction) and the two rays under the stroke.

export type Vec3 = [number, number, number];

export interface Plane {
  normal: Vec3; // unit
  d: number; // n·x = d on the plane
}

export const sub = (a: Vec3, b: Vec3): Vec3 => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
export const dot = (a: Vec3, b: Vec3): number => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
export const cross = (a: Vec3, b: Vec3): Vec3 =>
  [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
export const norm = (a: Vec3): number => Math.hypot(a[0], a[1], a[2]);

/**
 * The plane through the world points p0, p1 (the stroke's ends, e.g. on the near plane)
 * that contains the view direction dir there. Null for a stroke too short to define one.
 */
export function planeFromStroke(p0: Vec3, p1: Vec3, dir: Vec3): Plane | null {
  const along = sub(p1, p0);
  const n = cross(along, dir);
  const len = norm(n);
  // 1e-9 of the stroke length times the direction: a stroke along the view direction or of
  // no length leaves no plane.
  if (len <= 1e-9 * norm(along) * norm(dir) || len === 0) return null;
  const normal: Vec3 = [n[0] / len, n[1] / len, n[2] / len];
  return { normal, d: dot(normal, p0) };
}

/** The same plane facing the other way (keeps the other half). */
export function flip(p: Plane): Plane {
  return { normal: [-p.normal[0], -p.normal[1], -p.normal[2]], d: -p.d };
}
