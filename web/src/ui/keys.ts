// Keyboard shortcuts (ignored while typing in a form field).

import type { ColourMode, Controller } from "../app/controller";
import type { Panel } from "./panel";

const COLOURS: ColourMode[] = ["label", "activation", "contraction", "strain"];
const SPEEDS = [0.25, 0.5, 1, 2];

export function wireKeys(app: Controller, panel: Panel, toggleHelp: (show?: boolean) => void): void {
  window.addEventListener("keydown", (e) => {
    const t = e.target as HTMLElement | null;
    if (t && ["INPUT", "SELECT", "TEXTAREA"].includes(t.tagName)) return;
    if (t && t.tagName === "BUTTON" && (e.key === " " || e.key === "Enter")) return; // the click does it
    const dt = 0.02 * app.params.cycle;
    const colour = document.getElementById("colour") as HTMLSelectElement | null;
    const handled = (() => {
      switch (e.key) {
        case " ": panel.togglePlay(); return true;
        case "ArrowRight": app.setTime(app.time() + dt); return true;
        case "ArrowLeft": app.setTime(app.time() - dt); return true;
        case "+": case "=": app.clock.speed = SPEEDS[Math.min(3, SPEEDS.indexOf(app.clock.speed) + 1)] ?? 1; return true;
        case "-": app.clock.speed = SPEEDS[Math.max(0, SPEEDS.indexOf(app.clock.speed) - 1)] ?? 1; return true;
        case "1": case "2": case "3": case "4":
          app.setColourMode(COLOURS[Number(e.key) - 1]);
          if (colour) colour.value = COLOURS[Number(e.key) - 1];
          return true;
        case "o": panel.setTool("orbit"); return true;
        case "c": panel.setTool("cut"); return true;
        case "d": panel.setTool("drag"); return true;
        case "f": app.flipCut(); return true;
        case "x": app.clearCut(); return true;
        case "b": {
          app.showFibres = !app.showFibres;
          const box = document.getElementById("fibres") as HTMLInputElement | null;
          if (box) box.checked = app.showFibres;
          return true;
        }
        case "r": app.renderer.resetView(); return true;
        case "R": app.resetState(); return true;
        case "h": case "?": toggleHelp(); return true;
        case "Escape": toggleHelp(false); panel.setTool("orbit"); return true;
        default: return false;
      }
    })();
    if (handled) e.preventDefault();
  });
}
