// Exports the built app with the built-in heart into a fresh folder
// (`cardiokin export-web`) and serves it on 127.0.0.1 for the tests (CARDIOKIN_URL).
import { execFileSync } from "node:child_process";
import { existsSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { fileURLToPath } from "node:url";
import { serve } from "./serve.mjs";

const CARDIOKIN = fileURLToPath(new URL("../../.venv/bin/cardiokin", import.meta.url));

export default async function globalSetup(): Promise<() => Promise<void>> {
  if (!existsSync(CARDIOKIN)) throw new Error(`${CARDIOKIN} is missing: run make first`);
  const folder = mkdtempSync(join(tmpdir(), "cardiokin-e2e-"));
  const model = process.env.CARDIOKIN_E2E_MODEL;
  execFileSync(CARDIOKIN, ["export-web", folder, ...(model ? ["--model", model] : [])], { stdio: "inherit" });
  const server = await serve([folder]);
  process.env.CARDIOKIN_URL = server.url;
  return async () => {
    await server.close();
    rmSync(folder, { recursive: true, force: true });
  };
}
