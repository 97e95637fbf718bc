// The help overlay, written for someone who has never seen a heart simulator.

import { el } from "./dom";

const TEXT: [string, string][] = [
  ["What you see", "A model of the heart muscle beating in real time. Each part of the wall shortens " +
    "along its muscle fibres at its own time in the beat; the lower chambers (ventricles) squeeze " +
    "blood out, the upper ones (atria) contract first."],
  ["Look around", "Drag to turn the heart, scroll or pinch to zoom, right-drag to move it. R resets the view."],
  ["Cut (C)", "Draw a line across the heart: it is cut along that line, straight into the screen, and " +
    "the cut face is shown while it beats. F keeps the other half, X removes the cut."],
  ["Peel", "The peel slider removes the outer layers of the wall, so the deeper layers and their " +
    "fibres (tick Fibres) can be watched."],
  ["Drag (D)", "Press on the heart and pull: a force proportional to your pull acts there. Let go and " +
    "the heart recovers its beat."],
  ["Numbers", "Volume: the blood in each chamber. EF (ejection fraction): the share of it pushed out " +
    "in a beat, typically 55–70 % in a healthy heart. Wall: the thickness of the left ventricle's wall."],
  ["Controls", "Max contraction: how strongly the muscle shortens. Stiffness iterations: how firmly the " +
    "tissue holds its shape. Weights: whether neighbouring tissue is coupled along the fibres. The curve " +
    "editor sets how contraction rises and falls over the beat: drag its points."],
  ["Keys", "Space play/pause · ←/→ step in time · +/− speed · 1–4 colours · O turn · C cut · D drag · " +
    "B fibres · Shift+R reset the heart · H this help · Esc close"],
];

export function helpOverlay(root: HTMLElement, onClose: () => void): void {
  root.replaceChildren(el("div", { class: "help-box" },
    el("h2", {}, "The beating heart"),
    ...TEXT.map(([k, v]) => el("p", {}, el("b", {}, `${k}. `), v)),
    el("button", { type: "button", id: "help-close" }, "Close")));
  root.querySelector("#help-close")?.addEventListener("click", onClose);
  root.addEventListener("click", (e) => {
    if (e.target === root) onClose();
  });
}
