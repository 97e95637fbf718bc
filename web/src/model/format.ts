// Reads the browser model (docs/web.md, format version 1): model.json metadata plus the
// little-endian arrays of model.bin. Validation happens here, where the data enters.

export type CurveKind = "linear" | "smooth";

export interface CurveSpec {
  kind: CurveKind;
  phases: number[];
  values: number[];
}

export interface Chamber {
  name: string;
  triangles: Uint32Array;
  openings: Uint32Array[];
}

/** β = 0.5: the paper's even split, the only one a model without wall normals can take. */
export const PAPER_TRANSMURAL_SHARE = 0.5;

export interface SolverDefaults {
  maxContraction: number;
  stiffnessIterations: number;
  dt: number;
  damping: number;
  weights: "anisotropic" | "isotropic";
  volumePreservation: boolean;
  /** Rings of neighbours in every region (1, the paper's, where the model does not say). */
  regionRings: number;
  /** β, the fibre's expansion's share across the wall (0.5, the paper's, where not said). */
  transmuralShare: number;
}

/** The pericardium and anchors (docs/algorithm.md, "Supports") that hold the heart. */
export interface Supports {
  surface: Uint32Array;
  sliding: Uint32Array;
  /** k per sliding vertex. */
  stiffness: Float64Array;
  anchored: Uint32Array;
  anchorStiffness: number;
  /** Anchored vertices whose centroid places the heart (empty: its centre of mass does). */
  placing: Uint32Array;
}

export interface HeartModel {
  name: string;
  vertexCount: number;
  tetCount: number;
  labelNames: Map<number, string>;
  axis: [number, number, number];
  positions: Float64Array;
  tets: Uint32Array;
  masses: Float64Array;
  fibers: Float64Array;
  labels: Uint8Array;
  cellLabels: Uint8Array;
  boundary: Uint32Array;
  delay: Float64Array;
  activation: Float32Array;
  depth: Float32Array;
  chambers: Chamber[];
  thicknessPairs: Uint32Array | null;
  cycle: number;
  defaultCurve: CurveSpec;
  curves: Map<number, CurveSpec>;
  excludedLabels: number[];
  solver: SolverDefaults;
  /** null where the heart floats (no "boundary" section or pericardium false). */
  supports: Supports | null;
  /** Unit wall normals (3 per vertex) where the model has them (any split needs them), else null. */
  wallNormals: Float64Array | null;
  /** A^mc per vertex where a regional [contraction] sets it (at solver.maxContraction), else null. */
  vertexMaxContraction: Float64Array | null;
}

export class ModelError extends Error {}

interface ArraySpec {
  dtype: string;
  shape: number[];
  offset: number;
}

type Json = Record<string, unknown>;

const DTYPES: Record<string, { bytes: number; make: (b: ArrayBuffer, o: number, n: number) => ArrayLike<number> }> = {
  float64: { bytes: 8, make: (b, o, n) => new Float64Array(b, o, n) },
  float32: { bytes: 4, make: (b, o, n) => new Float32Array(b, o, n) },
  uint32: { bytes: 4, make: (b, o, n) => new Uint32Array(b, o, n) },
  uint8: { bytes: 1, make: (b, o, n) => new Uint8Array(b, o, n) },
};

function field(obj: Json, key: string, where: string): unknown {
  if (!(key in obj)) throw new ModelError(`${where}: missing "${key}"`);
  return obj[key];
}

function num(obj: Json, key: string, where: string): number {
  const v = field(obj, key, where);
  if (typeof v !== "number" || !Number.isFinite(v)) {
    throw new ModelError(`${where}: "${key}" must be a finite number, got ${JSON.stringify(v)}`);
  }
  return v;
}

function obj(v: unknown, where: string): Json {
  if (typeof v !== "object" || v === null || Array.isArray(v)) {
    throw new ModelError(`${where} must be an object`);
  }
  return v as Json;
}

function curve(v: unknown, where: string): CurveSpec {
  const c = obj(v, where);
  const kind = field(c, "kind", where);
  if (kind !== "linear" && kind !== "smooth") {
    throw new ModelError(`${where}: kind must be "linear" or "smooth", got ${JSON.stringify(kind)}`);
  }
  const phases = field(c, "phases", where) as number[];
  const values = field(c, "values", where) as number[];
  if (!Array.isArray(phases) || !Array.isArray(values) || phases.length !== values.length ||
      phases.length < 2) {
    throw new ModelError(`${where}: phases and values must be arrays of one length >= 2`);
  }
  return { kind, phases: phases.map(Number), values: values.map(Number) };
}

/** Typed view of one array of model.bin, checked against its declared dtype and shape. */
function readArray(bin: ArrayBuffer, arrays: Json, name: string, dtype: string,
                   width: number, rows: number | null): ArrayLike<number> {
  const spec = obj(field(arrays, name, "model.json arrays"), `array "${name}"`) as unknown as ArraySpec;
  if (spec.dtype !== dtype) {
    throw new ModelError(`array "${name}": dtype ${dtype} expected, got ${spec.dtype}`);
  }
  const shape = spec.shape;
  const count = shape.reduce((a, b) => a * b, 1);
  const w = shape.length > 1 ? shape[1] : 1;
  if (w !== width || (rows !== null && shape[0] !== rows)) {
    throw new ModelError(`array "${name}": shape (${rows ?? "k"}, ${width}) expected, got (${shape.join(", ")})`);
  }
  const bytes = DTYPES[dtype].bytes;
  if (spec.offset % 8 !== 0 || spec.offset + count * bytes > bin.byteLength) {
    throw new ModelError(`array "${name}": offset ${spec.offset} + ${count * bytes} bytes ` +
      `outside model.bin (${bin.byteLength} bytes) or not 8-byte aligned`);
  }
  return DTYPES[dtype].make(bin, spec.offset, count);
}

function checkIndices(a: Uint32Array, n: number, name: string): void {
  for (let i = 0; i < a.length; i++) {
    if (a[i] >= n) throw new ModelError(`array "${name}": entry ${i} = ${a[i]} is not a vertex (n = ${n})`);
  }
}

/** Parses model.json (already decoded) and model.bin into a validated HeartModel. */
export function parseModel(meta: unknown, bin: ArrayBuffer): HeartModel {
  const m = obj(meta, "model.json");
  if (m.format !== "cardiokin-web-model") {
    throw new ModelError(`model.json: format "cardiokin-web-model" expected, got ${JSON.stringify(m.format)}`);
  }
  if (m.version !== 1) throw new ModelError(`model.json: version 1 expected, got ${JSON.stringify(m.version)}`);
  const n = num(m, "vertices", "model.json");
  const t = num(m, "tets", "model.json");
  const arrays = obj(field(m, "arrays", "model.json"), "model.json arrays");
  const u32 = (name: string, w: number, rows: number | null) =>
    readArray(bin, arrays, name, "uint32", w, rows) as Uint32Array;
  const tets = u32("tets", 4, t);
  const boundary = u32("boundary", 3, null);
  checkIndices(tets, n, "tets");
  checkIndices(boundary, n, "boundary");
  const labelNames = new Map<number, string>();
  for (const [k, v] of Object.entries(obj(field(m, "label_names", "model.json"), "label_names"))) {
    labelNames.set(Number(k), String(v));
  }
  const chambers: Chamber[] = [];
  const chamberJson = m.chambers === undefined ? {} : obj(m.chambers, "model.json chambers");
  for (const [name, c] of Object.entries(chamberJson)) {
    const cj = obj(c, `chamber ${name}`);
    const triangles = u32(String(field(cj, "triangles", `chamber ${name}`)), 3, null);
    const openings = (field(cj, "openings", `chamber ${name}`) as string[]).map((o) => u32(o, 1, null));
    checkIndices(triangles, n, `chamber ${name} triangles`);
    openings.forEach((o, i) => checkIndices(o, n, `chamber ${name} opening ${i}`));
    chambers.push({ name, triangles, openings });
  }
  const timing = obj(field(m, "timing", "model.json"), "model.json timing");
  const curves = new Map<number, CurveSpec>();
  const curvesJson = timing.curves === undefined ? {} : obj(timing.curves, "timing.curves");
  for (const [k, v] of Object.entries(curvesJson)) curves.set(Number(k), curve(v, `timing.curves.${k}`));
  const solver = obj(field(m, "solver", "model.json"), "model.json solver");
  const weights = solver.weights === "isotropic" ? "isotropic" : "anisotropic";
  const axis = (m.axis as number[] | undefined) ?? [0, 0, 1];
  const pairs = "lv_thickness_pairs" in arrays ? u32("lv_thickness_pairs", 2, null) : null;
  if (pairs) checkIndices(pairs, n, "lv_thickness_pairs");
  const held = m.boundary === undefined ? {} : obj(m.boundary, "model.json boundary");
  let supports: Supports | null = null;
  if (held.pericardium === true) {
    const indices = (key: string, w: number) => {
      const a = u32(String(field(held, key, "boundary")), w, null);
      checkIndices(a, n, `boundary ${key}`);
      return a;
    };
    const sliding = indices("sliding", 1);
    const stiffness = readArray(bin, arrays, String(field(held, "stiffness", "boundary")), "float64", 1,
      sliding.length) as Float64Array;
    supports = {
      surface: indices("surface", 3), sliding, stiffness, anchored: indices("anchored", 1),
      anchorStiffness: num(held, "anchor_stiffness", "boundary"),
      placing: "placing" in held ? indices("placing", 1) : new Uint32Array(0),
    };
  }
  const share = solver.transmural_share === undefined ? PAPER_TRANSMURAL_SHARE
    : num(solver, "transmural_share", "solver");
  // Optional, but needed by any split other than the paper's (then "missing" names it).
  const wallNormals = !("wall_normal" in arrays) && share === PAPER_TRANSMURAL_SHARE ? null
    : readArray(bin, arrays, "wall_normal", "float64", 3, n) as Float64Array;
  return {
    name: String(m.name ?? "heart"),
    vertexCount: n,
    tetCount: t,
    labelNames,
    axis: [Number(axis[0]), Number(axis[1]), Number(axis[2])],
    positions: readArray(bin, arrays, "positions", "float64", 3, n) as Float64Array,
    tets,
    masses: readArray(bin, arrays, "masses", "float64", 1, n) as Float64Array,
    fibers: readArray(bin, arrays, "fibers", "float64", 3, n) as Float64Array,
    labels: readArray(bin, arrays, "labels", "uint8", 1, n) as Uint8Array,
    cellLabels: readArray(bin, arrays, "cell_labels", "uint8", 1, t) as Uint8Array,
    boundary,
    delay: readArray(bin, arrays, "delay", "float64", 1, n) as Float64Array,
    activation: readArray(bin, arrays, "activation", "float32", 1, n) as Float32Array,
    depth: readArray(bin, arrays, "depth", "float32", 1, n) as Float32Array,
    chambers,
    thicknessPairs: pairs,
    cycle: num(timing, "cycle_s", "timing"),
    defaultCurve: curve(field(timing, "default_curve", "timing"), "timing.default_curve"),
    curves,
    excludedLabels: ((timing.excluded_labels as number[] | undefined) ?? []).map(Number),
    solver: {
      maxContraction: num(solver, "max_contraction", "solver"),
      stiffnessIterations: num(solver, "stiffness_iterations", "solver"),
      dt: num(solver, "dt_s", "solver"),
      damping: num(solver, "damping", "solver"),
      weights,
      volumePreservation: solver.volume_preservation !== false,
      regionRings: solver.region_rings === undefined ? 1 : num(solver, "region_rings", "solver"),
      transmuralShare: share,
    },
    supports,
    wallNormals,
    vertexMaxContraction: "vertex_max_contraction" in arrays
      ? readArray(bin, arrays, "vertex_max_contraction", "float64", 1, n) as Float64Array : null,
  };
}

/** Fetches model.json and the model.bin beside it. */
export async function fetchModel(url: string): Promise<HeartModel> {
  const metaResp = await fetch(url);
  if (!metaResp.ok) throw new ModelError(`${url}: HTTP ${metaResp.status}`);
  const meta = await metaResp.json();
  const binUrl = new URL(String((meta as Json).bin ?? "model.bin"), new URL(url, location.href)).href;
  const binResp = await fetch(binUrl);
  if (!binResp.ok) throw new ModelError(`${binUrl}: HTTP ${binResp.status}`);
  return parseModel(meta, await binResp.arrayBuffer());
}
