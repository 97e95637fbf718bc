// Small DOM helpers for the panel.

export function el<K extends keyof HTMLElementTagNameMap>(tag: K, attrs: Record<string, string> = {},
                                                          ...children: (Node | string)[]): HTMLElementTagNameMap[K] {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  for (const c of children) e.append(c);
  return e;
}

/** A labelled range input; onInput gets the number. */
export function slider(label: string, id: string, min: number, max: number, step: number, value: number,
                       onInput: (v: number) => void, format: (v: number) => string = String): HTMLElement {
  const input = el("input", { type: "range", id, min: String(min), max: String(max), step: String(step),
    value: String(value) });
  const out = el("output", { for: id }, format(value));
  input.addEventListener("input", () => {
    const v = Number(input.value);
    out.textContent = format(v);
    onInput(v);
  });
  return el("label", { class: "row" }, el("span", {}, label), input, out);
}

export function select(label: string, id: string, options: [string, string][], value: string,
                       onChange: (v: string) => void): HTMLElement {
  const s = el("select", { id });
  for (const [v, text] of options) s.append(el("option", { value: v }, text));
  s.value = value;
  s.addEventListener("change", () => onChange(s.value));
  return el("label", { class: "row" }, el("span", {}, label), s);
}

export function button(text: string, id: string, onClick: () => void, title = ""): HTMLButtonElement {
  const b = el("button", { id, type: "button", title }, text);
  b.addEventListener("click", onClick);
  return b;
}

export function section(title: string, ...children: Node[]): HTMLElement {
  return el("section", {}, el("h2", {}, title), ...children);
}
