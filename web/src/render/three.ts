// The three.js renderer: one indexed mesh for the surface, non-indexed meshes for the peeled
// layer and the cut's cap, line segments for fibres. Only changed attributes are uploaded.

import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import type { Vec3 } from "../logic/plane";
import type { Frame, Pick, Ray, Renderer, Soup } from "./types";

const CAP_COLOUR = 0xb4b4b4; // the section a little darker than the surface
const FIBRE_COLOUR = 0xffe08a;

/** A growable dynamic buffer geometry for a Soup. */
class SoupGeometry {
  readonly geometry = new THREE.BufferGeometry();
  private capacity = 0;

  constructor(private readonly withColour: boolean) {}

  set(soup: Soup): void {
    if (soup.count > this.capacity) {
      this.capacity = Math.max(1024, Math.ceil(soup.count * 1.5));
      const pos = new THREE.BufferAttribute(new Float32Array(3 * this.capacity), 3);
      pos.setUsage(THREE.DynamicDrawUsage);
      this.geometry.setAttribute("position", pos);
      if (this.withColour) {
        const col = new THREE.BufferAttribute(new Float32Array(3 * this.capacity), 3);
        col.setUsage(THREE.DynamicDrawUsage);
        this.geometry.setAttribute("color", col);
      }
    }
    this.upload("position", soup.positions, soup.count);
    if (this.withColour && soup.colours) this.upload("color", soup.colours, soup.count);
    this.geometry.setDrawRange(0, soup.count);
    this.geometry.boundingSphere = null;
  }

  private upload(name: string, data: Float32Array, count: number): void {
    const attr = this.geometry.getAttribute(name) as THREE.BufferAttribute;
    (attr.array as Float32Array).set(data.subarray(0, 3 * count));
    attr.clearUpdateRanges();
    attr.addUpdateRange(0, 3 * count);
    attr.needsUpdate = true;
  }
}

export class ThreeRenderer implements Renderer {
  private readonly renderer: THREE.WebGLRenderer;
  private readonly scene = new THREE.Scene();
  private readonly camera = new THREE.PerspectiveCamera(40, 1, 1, 5000);
  private readonly controls: OrbitControls;
  private readonly surfaceGeometry = new THREE.BufferGeometry();
  private readonly surface: THREE.Mesh;
  private readonly layer = new SoupGeometry(true);
  private readonly layerMesh: THREE.Mesh;
  private readonly cap = new SoupGeometry(true);
  private readonly capMesh: THREE.Mesh;
  private readonly fibres = new SoupGeometry(false);
  private readonly fibreLines: THREE.LineSegments;
  private readonly marker: THREE.Mesh;
  private readonly pullLine: THREE.Line;
  private readonly clipPlane = new THREE.Plane();
  private readonly raycaster = new THREE.Raycaster();
  private layerVertices: Uint32Array | null = null;
  private home = { centre: new THREE.Vector3(), radius: 50, axis: new THREE.Vector3(0, 0, 1) };
  private triangles = 0;
  private readonly fullRatio = Math.min(window.devicePixelRatio, 2);
  private ratio = 1;
  private moved = true;

  constructor(private readonly container: HTMLElement) {
    this.renderer = new THREE.WebGLRenderer({ antialias: false, powerPreference: "high-performance" });
    this.renderer.setPixelRatio(this.fullRatio);
    this.renderer.localClippingEnabled = true;
    this.renderer.setClearColor(0x1b1e24);
    container.appendChild(this.renderer.domElement);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = false;
    this.controls.addEventListener("change", () => (this.moved = true));

    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x303848, 0.9));
    const light = new THREE.DirectionalLight(0xffffff, 2.2);
    light.position.set(0.3, 0.5, 1);
    this.camera.add(light);
    this.scene.add(this.camera);

    const clipping = [this.clipPlane];
    const shell = (): THREE.MeshLambertMaterial => new THREE.MeshLambertMaterial({
      vertexColors: true, flatShading: true, side: THREE.FrontSide, clippingPlanes: clipping,
    });
    this.surface = new THREE.Mesh(this.surfaceGeometry, shell());
    this.layerMesh = new THREE.Mesh(this.layer.geometry, shell());
    this.capMesh = new THREE.Mesh(this.cap.geometry, new THREE.MeshLambertMaterial({
      vertexColors: true, color: CAP_COLOUR, flatShading: true, side: THREE.DoubleSide,
    }));
    this.fibreLines = new THREE.LineSegments(this.fibres.geometry,
      new THREE.LineBasicMaterial({ color: FIBRE_COLOUR, clippingPlanes: clipping }));
    this.marker = new THREE.Mesh(new THREE.SphereGeometry(1, 12, 8),
      new THREE.MeshBasicMaterial({ color: 0x33ff99 }));
    this.pullLine = new THREE.Line(new THREE.BufferGeometry().setFromPoints(
      [new THREE.Vector3(), new THREE.Vector3()]), new THREE.LineBasicMaterial({ color: 0x33ff99 }));
    for (const o of [this.surface, this.layerMesh, this.capMesh, this.fibreLines]) o.frustumCulled = false;
    this.scene.add(this.surface, this.layerMesh, this.capMesh, this.fibreLines, this.marker, this.pullLine);
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
  }

  private resize(): void {
    const w = Math.max(1, this.container.clientWidth);
    const h = Math.max(1, this.container.clientHeight);
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = "100%";
    this.renderer.domElement.style.height = "100%";
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.moved = true;
  }

  setModel(boundary: Uint32Array, vertexCount: number, centre: Vec3, radius: number, axis: Vec3): void {
    const pos = new THREE.BufferAttribute(new Float32Array(3 * vertexCount), 3);
    pos.setUsage(THREE.DynamicDrawUsage);
    this.surfaceGeometry.setAttribute("position", pos);
    const col = new THREE.BufferAttribute(new Float32Array(3 * vertexCount), 3);
    col.setUsage(THREE.DynamicDrawUsage);
    this.surfaceGeometry.setAttribute("color", col);
    this.surfaceGeometry.setIndex(new THREE.BufferAttribute(boundary, 1));
    this.home = { centre: new THREE.Vector3(...centre), radius, axis: new THREE.Vector3(...axis).normalize() };
    this.resetView();
  }

  resetView(): void {
    const { centre, radius, axis } = this.home;
    // Anterior view, base up: the long axis points up the screen.
    const side = Math.abs(axis.y) < 0.9 ? new THREE.Vector3(0, -1, 0) : new THREE.Vector3(1, 0, 0);
    side.addScaledVector(axis, -side.dot(axis)).normalize();
    this.camera.up.copy(axis);
    this.camera.position.copy(centre).addScaledVector(side, radius * 3.2);
    this.camera.near = radius * 0.05;
    this.camera.far = radius * 20;
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(centre);
    this.controls.update();
    this.moved = true;
  }

  turn(towards: Vec3, angle: number): void {
    const offset = this.camera.position.clone().sub(this.controls.target);
    const axis = offset.clone().cross(new THREE.Vector3(...towards)).normalize();
    if (axis.lengthSq() === 0) return;
    offset.applyAxisAngle(axis, angle);
    this.camera.up.applyAxisAngle(axis, angle);
    this.camera.position.copy(this.controls.target).add(offset);
    this.controls.update();
    this.moved = true;
  }

  scale(): number {
    return this.ratio;
  }

  setScale(scale: number): void {
    this.ratio = scale;
    this.renderer.setPixelRatio(this.fullRatio * scale);
    this.resize();
  }

  viewChanged(): boolean {
    return this.moved;
  }

  setOrbit(enabled: boolean): void {
    this.controls.enabled = enabled;
  }

  draw(frame: Frame): void {
    const pos = this.surfaceGeometry.getAttribute("position") as THREE.BufferAttribute;
    const showLayer = frame.layer !== null;
    this.surface.visible = !showLayer;
    if (!showLayer) {
      (pos.array as Float32Array).set(frame.positions);
      pos.needsUpdate = true;
    }
    if (frame.colours) {
      const col = this.surfaceGeometry.getAttribute("color") as THREE.BufferAttribute;
      (col.array as Float32Array).set(frame.colours);
      col.needsUpdate = true;
    }
    this.surfaceGeometry.boundingSphere = null;
    this.layerMesh.visible = showLayer;
    if (frame.layer) this.layer.set(frame.layer);
    this.layerVertices = frame.layerVertices;
    this.capMesh.visible = frame.cap !== null && frame.cap.count > 0;
    if (frame.cap) this.cap.set(frame.cap);
    this.fibreLines.visible = frame.fibres !== null;
    if (frame.fibres) this.fibres.set(frame.fibres);
    this.setTwoSided(frame.clip !== null || frame.layer !== null);
    if (frame.clip) {
      this.clipPlane.normal.set(...frame.clip.normal);
      this.clipPlane.constant = -frame.clip.d;
    } else {
      this.clipPlane.normal.set(0, 0, 1);
      this.clipPlane.constant = 1e9; // far beyond any heart (mm): keeps everything
    }
    this.marker.visible = frame.marker !== null;
    this.pullLine.visible = frame.marker !== null && frame.pullTarget !== null;
    if (frame.marker) {
      this.marker.position.set(...frame.marker);
      this.marker.scale.setScalar(this.home.radius * 0.03);
      if (frame.pullTarget) {
        const p = this.pullLine.geometry.getAttribute("position") as THREE.BufferAttribute;
        p.setXYZ(0, ...frame.marker);
        p.setXYZ(1, ...frame.pullTarget);
        p.needsUpdate = true;
      }
    }
    const surfaceTris = showLayer ? (frame.layer?.count ?? 0) / 3 : (this.surfaceGeometry.index?.count ?? 0) / 3;
    this.triangles = surfaceTris + (frame.cap ? frame.cap.count / 3 : 0);
    this.controls.update();
    this.renderer.render(this.scene, this.camera);
    this.moved = false;
  }

  /**
   * The closed surface needs its front faces only (half the pixels on a CPU rasteriser);
   * a cut or a peeled layer shows the inside, so both sides are drawn then.
   */
  private setTwoSided(two: boolean): void {
    const side = two ? THREE.DoubleSide : THREE.FrontSide;
    for (const mesh of [this.surface, this.layerMesh]) {
      const m = mesh.material as THREE.Material;
      if (m.side !== side) {
        m.side = side;
        m.needsUpdate = true;
      }
    }
  }

  drawnTriangles(): number {
    return this.triangles;
  }

  ray(ndcX: number, ndcY: number): Ray {
    this.raycaster.setFromCamera(new THREE.Vector2(ndcX, ndcY), this.camera);
    const { origin, direction } = this.raycaster.ray;
    return { origin: [origin.x, origin.y, origin.z], dir: [direction.x, direction.y, direction.z] };
  }

  project(p: Vec3): [number, number] {
    const v = new THREE.Vector3(...p).project(this.camera);
    return [v.x, v.y];
  }

  viewDirection(): Vec3 {
    const d = new THREE.Vector3();
    this.camera.getWorldDirection(d);
    return [d.x, d.y, d.z];
  }

  pick(ndcX: number, ndcY: number): Pick | null {
    this.raycaster.setFromCamera(new THREE.Vector2(ndcX, ndcY), this.camera);
    const target = this.layerMesh.visible ? this.layerMesh : this.surface;
    target.geometry.computeBoundingSphere();
    const clip = this.clipPlane;
    const hit = this.raycaster.intersectObject(target, false)
      .find((h) => clip.distanceToPoint(h.point) >= 0);
    if (!hit || !hit.face) return null;
    const corners = [hit.face.a, hit.face.b, hit.face.c];
    const pos = target.geometry.getAttribute("position");
    let best = corners[0];
    let bestD = Infinity;
    for (const c of corners) {
      const d = hit.point.distanceToSquared(new THREE.Vector3().fromBufferAttribute(pos, c));
      if (d < bestD) {
        bestD = d;
        best = c;
      }
    }
    const vertex = target === this.layerMesh && this.layerVertices ? this.layerVertices[best] : best;
    return { point: [hit.point.x, hit.point.y, hit.point.z], vertex };
  }

  canvas(): HTMLCanvasElement {
    return this.renderer.domElement;
  }
}
