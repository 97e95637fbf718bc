"""A local server for the viewer: the built app at `/` and a model folder at `/model/`,
on 127.0.0.1 only (the standard library's threading HTTP server, read-only files)."""

from __future__ import annotations

import contextlib
import sys
import webbrowser
from collections.abc import Callable
from functools import partial
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any, TextIO
from urllib.parse import unquote, urlsplit

from cardiokin.errors import InputError
from cardiokin.viewer.export import MODEL_DIR

__all__ = ["HOST", "make_server", "serve"]

HOST = "127.0.0.1"
#: Types some platforms' mimetypes tables lack; browsers insist on application/wasm for
#: WebAssembly.instantiateStreaming and on a JavaScript type for modules.
TYPES = {".wasm": "application/wasm", ".js": "text/javascript", ".mjs": "text/javascript",
         ".json": "application/json", ".bin": "application/octet-stream"}


class _Handler(SimpleHTTPRequestHandler):
    """Files of the app folder, except `/model/...`, which comes from the model folder."""

    extensions_map = {**SimpleHTTPRequestHandler.extensions_map, **TYPES}

    def __init__(self, *args: Any, model_dir: Path, **kwargs: Any) -> None:
        self.model_dir = model_dir
        super().__init__(*args, **kwargs)

    def _model_file(self, path: str) -> str | None:
        """The model file a `/model/NAME` request names ("" for a bad one), None for an
        app file."""
        parts = unquote(urlsplit(path).path).split("/")
        if len(parts) < 3 or parts[1] != MODEL_DIR:
            return None
        # Only the folder's own files: no sub-paths, no way out of it.
        ok = len(parts) == 3 and parts[2] not in ("", ".", "..") and "\\" not in parts[2]
        return parts[2] if ok else ""

    def send_head(self) -> Any:
        if self._model_file(self.path) == "":
            self.send_error(404, "no such model file")
            return None
        return super().send_head()

    def translate_path(self, path: str) -> str:
        name = self._model_file(path)
        if name:
            return str(self.model_dir / name)
        return super().translate_path(path)

    def end_headers(self) -> None:
        self.send_header("Cache-Control", "no-store")  # a re-served model must not go stale
        super().end_headers()

    def log_message(self, format: str, *args: Any) -> None:
        pass  # a quiet terminal: the URL is all the user needs


def make_server(app: Path, model_dir: Path, port: int = 0) -> ThreadingHTTPServer:
    """The server bound to 127.0.0.1:`port` (0 = any free port), not yet serving."""
    handler = partial(_Handler, directory=str(app), model_dir=Path(model_dir))
    try:
        return ThreadingHTTPServer((HOST, port), handler)
    except OSError as exc:
        raise InputError(f"cannot serve on {HOST}:{port}: {exc.strerror or exc}") from exc


def serve(app: Path, model_dir: Path, port: int = 0, open_browser: bool = True,
          out: TextIO = sys.stdout,
          on_ready: Callable[[ThreadingHTTPServer], None] | None = None) -> None:
    """Serves until interrupted (Ctrl-C), printing the URL first."""
    server = make_server(app, model_dir, port)
    url = f"http://{HOST}:{server.server_address[1]}/"
    print(f"cardiokin viewer: {url}  (Ctrl-C stops)", file=out, flush=True)
    if open_browser:
        with contextlib.suppress(webbrowser.Error):
            webbrowser.open(url)
    if on_ready is not None:
        on_ready(server)
    try:
        server.serve_forever()
    finally:
        server.server_close()
