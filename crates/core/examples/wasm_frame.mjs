// Times frames of the wasm_frame example: node wasm_frame.mjs FILE.wasm N_SIDE FRAMES
import { readFileSync } from "node:fs";

const [file, nSide = "23", frames = "30"] = process.argv.slice(2);
const { instance } = await WebAssembly.instantiate(readFileSync(file), {});
const { setup, frame } = instance.exports;
const n = setup(Number(nSide));
frame(); // warm-up: the first frame includes compilation tiers
const times = [];
for (let k = 0; k < Number(frames); k++) {
  const t0 = performance.now();
  frame();
  times.push(performance.now() - t0);
}
times.sort((a, b) => a - b);
console.log(`wasm vertices ${n} median ${times[times.length >> 1].toFixed(2)} min ${times[0].toFixed(2)} ms/frame`);
