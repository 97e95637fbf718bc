import { defineConfig } from "@playwright/test";
import { CHROMIUM, CHROMIUM_ARGS } from "./e2e/chromium.mjs";

// Debian's headless Chromium (web/scripts/ensure-chromium), one worker: the machine is small
// and WebGL renders on the CPU.
export default defineConfig({
  testDir: "e2e",
  testMatch: "*.spec.ts",
  globalSetup: "./e2e/global-setup.ts",
  workers: 1,
  fullyParallel: false,
  timeout: 60_000,
  reporter: "list",
  outputDir: "test-results/artifacts",
  use: {
    viewport: { width: 1100, height: 720 },
    launchOptions: { executablePath: CHROMIUM, args: CHROMIUM_ARGS },
  },
});
