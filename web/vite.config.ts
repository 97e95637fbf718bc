import { defineConfig } from "vitest/config";

// The app is built into the Python package so that `cardiokin view` serves it; base './'
// keeps every URL relative, so the folder works from any static server and sub-path.
export default defineConfig({
  base: "./",
  build: {
    outDir: "../python/cardiokin/viewer/app",
    emptyOutDir: true,
    target: "es2022",
    chunkSizeWarningLimit: 1000,
  },
  test: {
    include: ["tests/**/*.test.ts"],
    environment: "node",
  },
});
