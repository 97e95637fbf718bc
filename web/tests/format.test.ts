import { describe, expect, it } from "vitest";
import { ModelError, parseModel } from "../src/model/format";
import { cubeGrid } from "./meshes";
import { modelFiles } from "./modelFile";

describe("parseModel", () => {
  const m = cubeGrid(2);

  it("reads every array back as written", () => {
    const { meta, bin } = modelFiles(m);
    const model = parseModel(meta, bin);
    expect(model.vertexCount).toBe(27);
    expect(model.tetCount).toBe(48);
    expect(Array.from(model.positions)).toEqual(Array.from(m.positions));
    expect(Array.from(model.tets)).toEqual(Array.from(m.tets));
    expect(model.labelNames.get(1)).toBe("LV");
    expect(model.solver.weights).toBe("anisotropic");
    expect(model.defaultCurve.phases).toEqual([0, 0.5, 1]);
    expect(model.thicknessPairs).toBeNull();
  });

  it("names the array with the wrong dtype", () => {
    const { meta, bin } = modelFiles(m, { depth: [new Float64Array(27), [27]] });
    expect(() => parseModel(meta, bin)).toThrowError(/array "depth": dtype float32 expected, got float64/);
  });

  it("names the tet entry that is not a vertex", () => {
    const tets = m.tets.slice();
    tets[13] = 99;
    const { meta, bin } = modelFiles({ ...m, tets });
    expect(() => parseModel(meta, bin)).toThrowError(/array "tets": entry 13 = 99 is not a vertex/);
  });

  it("reads the supports of a held heart, and none for a floating one", () => {
    expect(parseModel(modelFiles(m).meta, modelFiles(m).bin).supports).toBeNull();
    const { meta, bin } = modelFiles(m, {
      pericardium_triangles: [new Uint32Array([0, 1, 4]), [1, 3]],
      sliding_vertices: [new Uint32Array([0, 1, 4]), [3]],
      sliding_stiffness: [new Float64Array([1, 0.5, 0.25]), [3]],
      anchored_vertices: [new Uint32Array([26]), [1]],
    });
    const boundary = { pericardium: true, surface: "pericardium_triangles", sliding: "sliding_vertices",
      stiffness: "sliding_stiffness", anchored: "anchored_vertices", anchor_stiffness: 0.5 };
    const s = parseModel({ ...meta, boundary }, bin).supports;
    expect(s && Array.from(s.sliding)).toEqual([0, 1, 4]);
    expect(s && Array.from(s.stiffness)).toEqual([1, 0.5, 0.25]);
    expect(s && [s.anchorStiffness, s.anchored[0]]).toEqual([0.5, 26]);
    expect(s && s.placing.length).toBe(0); // a model from before the placement: none
    const placed = parseModel({ ...meta, boundary: { ...boundary, placing: "anchored_vertices" } }, bin).supports;
    expect(placed && Array.from(placed.placing)).toEqual([26]);
    const missing = { ...boundary, anchored: "missing" };
    expect(() => parseModel({ ...meta, boundary: missing }, bin)).toThrowError(/missing/);
    const short = { ...boundary, sliding: "anchored_vertices" };
    expect(() => parseModel({ ...meta, boundary: short }, bin)).toThrowError(/sliding_stiffness": shape \(1, 1\)/);
  });

  it("reads the region rings, 1 where the model does not say", () => {
    const { meta, bin } = modelFiles(m);
    const solver = meta.solver as Record<string, unknown>;
    expect(parseModel(meta, bin).solver.regionRings).toBe(1);
    expect(parseModel({ ...meta, solver: { ...solver, region_rings: 2 } }, bin).solver.regionRings).toBe(2);
    expect(() => parseModel({ ...meta, solver: { ...solver, region_rings: "2" } }, bin))
      .toThrowError(/region_rings/);
  });

  it("reads the transmural share, 0.5 and no wall normals where the model does not say", () => {
    const plain = modelFiles(m);
    const solver = plain.meta.solver as Record<string, unknown>;
    const paper = parseModel(plain.meta, plain.bin);
    expect([paper.solver.transmuralShare, paper.wallNormals]).toEqual([0.5, null]);
    const normals = new Float64Array(3 * 27).map((_, i) => (i % 3 === 2 ? 1 : 0));
    const { meta, bin } = modelFiles(m, { wall_normal: [normals, [27, 3]] });
    const split = parseModel({ ...meta, solver: { ...solver, transmural_share: 0.8 } }, bin);
    expect(split.solver.transmuralShare).toBe(0.8);
    expect(Array.from(split.wallNormals ?? [])).toEqual(Array.from(normals));
    expect(() => parseModel({ ...plain.meta, solver: { ...solver, transmural_share: 0.8 } }, plain.bin))
      .toThrowError(/missing "wall_normal"/);
  });

  it("refuses an array outside model.bin and a wrong version", () => {
    const { meta, bin } = modelFiles(m);
    expect(() => parseModel(meta, bin.slice(0, 100))).toThrowError(ModelError);
    expect(() => parseModel({ ...meta, version: 2 }, bin)).toThrowError(/version 1 expected/);
  });
});
