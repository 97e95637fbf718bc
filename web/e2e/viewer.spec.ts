// The page in real headless Chromium: loading, beating, EF, cut, drag, peel. Each state is
// saved as a screenshot under test-results/ for the report. Assertions read window.cardiokin
// (the page's test hook) rather than guessing from pixels.
import { expect, Page, test } from "@playwright/test";
import type { ViewerState } from "../src/app/hook";

test.describe.configure({ mode: "serial" });

let page: Page;
const errors: string[] = [];

const state = (): Promise<ViewerState> => page.evaluate(() => window.cardiokin!.state());
const shot = (name: string) => page.screenshot({ path: `test-results/${name}.png` });
const dist = (a: number[], b: number[]) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
/**
 * Waits until the page has drawn `count` more frames, or one if paused: a paused heart is
 * drawn only on a change, so the wait asks for one drawing of everything changed so far.
 */
async function frames(count: number): Promise<void> {
  const s = await state();
  if (!s.playing) await page.evaluate(() => window.cardiokin!.redraw());
  await page.waitForFunction((n) => window.cardiokin!.state().frame >= n, s.frame + (s.playing ? count : 1));
}

test.beforeAll(async ({ browser }) => {
  page = await browser.newPage();
  page.on("console", (m) => {
    if (m.type() === "error") errors.push(m.text());
  });
  page.on("pageerror", (e) => errors.push(e.message));
  page.on("response", (r) => {
    if (r.status() >= 400) errors.push(`HTTP ${r.status()} ${r.url()}`);
  });
  await page.goto(process.env.CARDIOKIN_URL!);
  await page.waitForFunction(() => window.cardiokin !== undefined || window.cardiokinError !== undefined);
});

test.afterAll(async () => {
  await page.close();
});

test("loads the built-in heart with no console errors", async () => {
  expect(await page.evaluate(() => window.cardiokinError ?? null)).toBeNull();
  await frames(3);
  const s = await state();
  expect(s.model.vertices).toBeGreaterThan(1000);
  expect(s.drawnTriangles).toBeGreaterThan(1000);
  expect(Object.keys(s.volumes)).toEqual(expect.arrayContaining(["LV", "RV"]));
  expect(s.firstFrameMs).not.toBeNull();
  await expect(page.locator("#volume-LV")).toContainText("mL");
  await shot("01-loaded");
  expect(errors).toEqual([]);
});

test("positions change between frames", async () => {
  const a = await state();
  await page.waitForFunction((t) => window.cardiokin!.state().time > t + 0.02, a.time);
  const b = await state();
  expect(b.frame).toBeGreaterThan(a.frame);
  expect(b.positionsChecksum).not.toBe(a.positionsChecksum);
});

test("raising the max contraction raises the displayed EF", async () => {
  await page.evaluate(() => window.cardiokin!.play(false));
  const efAt = async (maxContraction: number): Promise<number> => {
    await page.evaluate(async (a) => {
      const ck = window.cardiokin!;
      ck.setParam("maxContraction", a);
      ck.reset();
      await ck.advance(Math.round(ck.state().params.cycle / ck.state().params.dt) + 1); // one whole cycle
    }, maxContraction);
    const s = await state();
    expect(s.ef.LV).not.toBeNull();
    // The panel shows the same EF (refreshed a few times a second).
    await expect(page.locator("#ef-LV")).toHaveText(`${(100 * s.ef.LV!).toFixed(1)} %`);
    return s.ef.LV!;
  };
  const low = await efAt(0.2);
  const high = await efAt(0.5);
  await shot("02-ef-high-contraction");
  console.log(`EF of the LV: ${(100 * low).toFixed(1)} % at A^mc = 0.2, ${(100 * high).toFixed(1)} % at 0.5`);
  // EF grows with the contraction; 5 points: well above the sampling of one cycle.
  expect(high).toBeGreaterThan(low + 0.05);
  await page.evaluate(() => window.cardiokin!.play(true));
});

test("a cut changes what is drawn and shows the cross-section", async () => {
  await frames(2);
  const before = await state();
  expect(before.capTriangles).toBe(0);
  await page.keyboard.press("c");
  const box = (await page.locator("#view canvas").first().boundingBox())!;
  const x = box.x + box.width * 0.52;
  await page.mouse.move(x, box.y + 20);
  await page.mouse.down();
  await page.mouse.move(x, box.y + box.height / 2, { steps: 4 });
  await page.mouse.move(x, box.y + box.height - 20, { steps: 4 });
  await page.mouse.up();
  await frames(2);
  const cut = await state();
  expect(cut.cut).toBe(true);
  expect(cut.capTriangles).toBeGreaterThan(50);
  expect(cut.drawnTriangles).not.toBe(before.drawnTriangles);
  await shot("03-cut");
  // The section follows the beat: its triangles are recomputed as the heart moves.
  await page.waitForFunction((t) => window.cardiokin!.state().time > t + 0.1, cut.time);
  expect((await state()).capTriangles).toBeGreaterThan(50);
  await page.keyboard.press("x");
  await frames(1);
  expect((await state()).capTriangles).toBe(0);
});

test("a drag moves the grabbed point and the heart recovers after release", async () => {
  await page.evaluate(() => {
    const ck = window.cardiokin!;
    ck.play(false);
    ck.setParam("maxContraction", 0); // a still heart: what moves is the drag's doing
    ck.reset();
  });
  await page.keyboard.press("d");
  await frames(1);
  const box = (await page.locator("#view canvas").first().boundingBox())!;
  // The LV free wall, a little right of and below the centre of the view.
  let grabbed: number | null = null;
  for (const [fx, fy] of [[0.55, 0.6], [0.5, 0.5], [0.6, 0.5], [0.45, 0.55]]) {
    await page.mouse.move(box.x + fx * box.width, box.y + fy * box.height);
    await page.mouse.down();
    grabbed = (await state()).grabbed;
    if (grabbed !== null) break;
    await page.mouse.up();
  }
  expect(grabbed).not.toBeNull();
  const rest = await page.evaluate((v) => window.cardiokin!.vertex(v), grabbed!);
  const shape = () => page.evaluate((v) => window.cardiokin!.shapeChange(v), grabbed!);
  await page.mouse.move(box.x + 0.75 * box.width, box.y + 0.45 * box.height, { steps: 5 });
  await page.evaluate(() => window.cardiokin!.advance(40)); // resolves once the page shows them
  const pulled = await page.evaluate((v) => window.cardiokin!.vertex(v), grabbed!);
  const deformed = await shape();
  await frames(2);
  await shot("04-drag");
  expect(dist(pulled, rest)).toBeGreaterThan(2); // mm; the pull on screen is several cm in the model
  expect(deformed).toBeGreaterThan(0.5); // mm: the pull deforms, it does not only move the heart
  await page.mouse.up();
  expect((await state()).grabbed).toBeNull();
  await page.evaluate(() => window.cardiokin!.advance(200));
  const left = await shape();
  console.log(`drag: grabbed point moved ${dist(pulled, rest).toFixed(1)} mm, shape change ` +
    `${deformed.toFixed(2)} mm, ${left.toFixed(3)} mm 2 s after release`);
  // Recovered: the shape (the free heart may keep a small rigid drift) within a tenth.
  expect(left).toBeLessThan(0.1 * deformed);
  await frames(2);
  await shot("05-recovered");
  await page.evaluate(() => {
    const ck = window.cardiokin!;
    ck.setParam("maxContraction", 0.5);
    ck.setTool("orbit");
    ck.play(true);
  });
});

test("peeling shows a deeper layer with its fibres", async () => {
  await page.evaluate(() => {
    window.cardiokin!.setPeel(0.5);
    window.cardiokin!.setFibres(true);
  });
  await frames(3);
  const s = await state();
  expect(s.layerTriangles).toBeGreaterThan(100);
  await shot("06-peel-fibres");
  await page.evaluate(() => {
    window.cardiokin!.setPeel(0);
    window.cardiokin!.setFibres(false);
    window.cardiokin!.setColour("activation");
  });
  await frames(2);
  expect((await state()).layerTriangles).toBe(0);
  await shot("07-activation");
});

test("the solver runs in a worker and gives the frames the page's own solver gives", async ({ browser }) => {
  const other = await browser.newPage();
  other.on("pageerror", (e) => errors.push(e.message));
  await other.goto(`${process.env.CARDIOKIN_URL!}?solver=page`);
  await other.waitForFunction(() => window.cardiokin !== undefined || window.cardiokinError !== undefined);
  const params = await other.evaluate(() => window.cardiokin!.state().params);
  const run = (p: Page) => p.evaluate(async (params) => {
    const ck = window.cardiokin!;
    ck.play(false);
    for (const [name, value] of Object.entries(params)) ck.setParam(name as "dt", value as number);
    ck.reset();
    await ck.advance(30);
    const s = ck.state();
    return { solver: s.solver, checksum: s.positionsChecksum, time: s.time, volumes: s.volumes };
  }, params);
  const [worker, onPage] = [await run(page), await run(other)];
  await other.close();
  expect([worker.solver, onPage.solver]).toEqual(["worker", "page"]);
  expect(worker.time).toBeGreaterThan(0);
  expect({ ...worker, solver: "" }).toEqual({ ...onPage, solver: "" }); // bit for bit
  await page.evaluate(() => window.cardiokin!.play(true));
});

test("the help overlay opens with h and closes with Escape", async () => {
  await expect(page.locator("#help")).toBeHidden();
  await page.keyboard.press("h");
  await expect(page.locator("#help")).toBeVisible();
  await expect(page.locator("#help")).toContainText("ejection fraction");
  await shot("08-help");
  await page.keyboard.press("Escape");
  await expect(page.locator("#help")).toBeHidden();
  expect(errors).toEqual([]);
});
