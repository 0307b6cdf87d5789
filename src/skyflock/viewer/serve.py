"""Serve one viewer page on 127.0.0.1 (never on another interface), and open a browser."""

from __future__ import annotations

import os
import sys
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

from skyflock.errors import ConfigError

HOST = "127.0.0.1"
DEFAULT_PORT = 8000  # when no port is asked for; taken: any free port


def make_server(page: str | Path, port: int = 8000) -> ThreadingHTTPServer:
    """A server on 127.0.0.1:``port`` (0: any free port) that answers ``/`` and ``/NAME``
    with the page (read on each request) and 404 otherwise; start it with serve_forever()."""
    page = Path(page)
    if not 0 <= port <= 65535:
        raise ConfigError("--port", port, "0 (any free port) to 65535")

    class Handler(BaseHTTPRequestHandler):
        def do_GET(self):
            if self.path.split("?")[0] not in ("/", f"/{page.name}"):
                self.send_error(404)
                return
            body = page.read_bytes()
            self.send_response(200)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args):  # quiet: the command prints the address once
            pass

    try:
        return ThreadingHTTPServer((HOST, port), Handler)
    except OSError as exc:
        raise ConfigError("--port", port, f"a free port ({exc.strerror})") from None


def url_of(server: ThreadingHTTPServer, page: str | Path) -> str:
    """The address of the page on a running server."""
    return f"http://{HOST}:{server.server_address[1]}/{Path(page).name}"


def has_display() -> bool:
    """Whether a browser window can be shown: macOS and Windows, or an X / Wayland display."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def open_server(page: str | Path, port: int | None = None) -> ThreadingHTTPServer:
    """The server of ``page`` on ``port`` (None: DEFAULT_PORT, or any free port if it is
    taken), opened before the page is written so that a bad port is refused first."""
    try:
        return make_server(page, DEFAULT_PORT if port is None else port)
    except ConfigError:
        if port is not None:
            raise
        return make_server(page, 0)


def serve(page: str | Path, port: int | None = None, open_browser: bool = True,
          echo=print, server: ThreadingHTTPServer | None = None) -> None:  # fmt: skip
    """Serve ``page`` until Ctrl-C on ``server`` (or one from :func:`open_server` on
    ``port``); open it in the default browser when asked and a display exists (else only
    print the address)."""
    import webbrowser

    server = server or open_server(page, port)
    url = url_of(server, page)
    echo(f"serving: {url}  (Ctrl-C stops)")
    if open_browser and has_display():
        webbrowser.open(url)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
