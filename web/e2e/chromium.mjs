// Debian's headless Chromium as Playwright launches it here: the system binary (nothing is
// downloaded), WebGL2 on SwiftShader, no network beyond the test server, a fresh profile.
import { mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

export const CHROMIUM = process.env.CARDIOKIN_CHROMIUM ?? "/usr/bin/chromium";

export const CHROMIUM_ARGS = [
  "--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
  "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update",
  "--disable-sync",
];

export function freshProfile() {
  return mkdtempSync(join(tmpdir(), "cardiokin-chromium-"));
}
