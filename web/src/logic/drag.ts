// Dragging: a force proportional to the pull (target − grabbed point) on the grabbed
// vertex and its 1-ring, scaled by each vertex's mass so that `gain` is the fraction of the
// pull the unconstrained goal would move in one frame (x + h²f/m in the core's step).

import type { Vec3 } from "./plane";

export interface DragForce {
  vertex: number;
  force: Vec3; // µN = g·mm/s²
}

/**
 * Forces for pulling vertex `grabbed` (at `current`) towards `target`: f_r = gain · m_r / h² ·
 * pull on the grabbed vertex and its neighbours; the pull is capped at maxPull mm so a wild
 * drag cannot fling the mesh.
 */
export function pullForces(grabbed: number, ring: ArrayLike<number>, current: Vec3, target: Vec3,
                           masses: ArrayLike<number>, dt: number, gain: number,
                           maxPull: number): DragForce[] {
  let pull: Vec3 = [target[0] - current[0], target[1] - current[1], target[2] - current[2]];
  const len = Math.hypot(pull[0], pull[1], pull[2]);
  if (len > maxPull) pull = [pull[0] * maxPull / len, pull[1] * maxPull / len, pull[2] * maxPull / len];
  const out: DragForce[] = [];
  for (const v of [grabbed, ...Array.from(ring)]) {
    const k = (gain * masses[v]) / (dt * dt);
    out.push({ vertex: v, force: [k * pull[0], k * pull[1], k * pull[2]] });
  }
  return out;
}

/** The point where the ray origin + s·dir meets the plane through p with normal n. */
export function rayPlane(origin: Vec3, dir: Vec3, p: Vec3, n: Vec3): Vec3 | null {
  const den = dir[0] * n[0] + dir[1] * n[1] + dir[2] * n[2];
  if (Math.abs(den) < 1e-12) return null; // parallel: the ray never meets it
  const s = ((p[0] - origin[0]) * n[0] + (p[1] - origin[1]) * n[1] + (p[2] - origin[2]) * n[2]) / den;
  return [origin[0] + s * dir[0], origin[1] + s * dir[1], origin[2] + s * dir[2]];
}
