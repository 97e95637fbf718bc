// A tiny static file server on 127.0.0.1 for the e2e tests and the benchmark: the folders
// are served as one tree (later ones answer what the first lacks), no directory listings.
import { createServer } from "node:http";
import { readFile, stat } from "node:fs/promises";
import { extname, join, normalize, sep } from "node:path";

const TYPES = {
  ".html": "text/html; charset=utf-8", ".js": "text/javascript", ".css": "text/css",
  ".json": "application/json", ".wasm": "application/wasm", ".bin": "application/octet-stream",
  ".png": "image/png", ".svg": "image/svg+xml",
};

async function find(roots, urlPath) {
  const rel = normalize(decodeURIComponent(urlPath)).replace(/^([/\\])+/, "");
  if (rel.split(sep).includes("..")) return null;
  for (const root of roots) {
    let file = join(root, rel);
    try {
      if ((await stat(file)).isDirectory()) file = join(file, "index.html");
      await stat(file);
      return file;
    } catch {
      // not in this root
    }
  }
  return null;
}

/** Starts serving `roots`; resolves to {url, close()}. Port 0 picks a free port. */
export function serve(roots, port = 0) {
  const server = createServer(async (req, res) => {
    const path = new URL(req.url ?? "/", "http://127.0.0.1").pathname;
    const file = await find(roots, path);
    if (!file) {
      res.writeHead(404, { "content-type": "text/plain" }).end(`not found: ${path}`);
      return;
    }
    const body = await readFile(file);
    res.writeHead(200, { "content-type": TYPES[extname(file)] ?? "application/octet-stream",
      "cache-control": "no-store" }).end(body);
  });
  return new Promise((resolve) => {
    server.listen(port, "127.0.0.1", () => {
      const { port: p } = server.address();
      resolve({ url: `http://127.0.0.1:${p}/`, close: () => new Promise((r) => server.close(() => r())) });
    });
  });
}
