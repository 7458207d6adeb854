"""The local web server of ``festvis annotate``.

It serves one page (``static/``: HTML, JavaScript, CSS; nothing from the network), the
two photos, the page's configuration (the reference points to mark, the diagram of
where each lies on the base model, the photos' sizes) and takes the finished
landmarks back, which it writes to the output file atomically.

Safety
------
* It listens on 127.0.0.1 only: :func:`check_bind_address` refuses any other
  address (an annotation session must not be reachable from the network).
* It serves a fixed list of paths. Anything else — ``../``, percent-encoded
  variants (``%2e%2e``, ``%2f``), absolute paths, other files — is 404: the request
  path is looked up as-is in that list and never mapped onto the file system.
* Requests whose ``Host`` header is not this server's loopback address are refused
  (403), which defeats DNS-rebinding pages; saving needs a per-session token that
  only the page itself can read.

Uses only the standard library's :mod:`http.server` (``ThreadingHTTPServer``).
"""

from __future__ import annotations

import json
import secrets
import threading
from collections.abc import Callable
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from ..errors import FestvisError, InputError, UsageError

#: The only address the server binds to.
LOOPBACK = "127.0.0.1"
STATIC_FILES = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/app.js": ("app.js", "text/javascript; charset=utf-8"),
    "/app.css": ("app.css", "text/css; charset=utf-8"),
}
IMAGE_TYPES = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg",
               ".gif": "image/gif", ".webp": "image/webp", ".bmp": "image/bmp"}
MAX_BODY = 1 << 20


def check_bind_address(host: str) -> str:
    """Return the address to bind to, or raise :class:`UsageError` for anything but loopback.

    ``"127.0.0.1"`` and ``"localhost"`` are accepted (both mean 127.0.0.1).
    """
    if host in (LOOPBACK, "localhost"):
        return LOOPBACK
    raise UsageError(f"refusing to serve the annotation page on {host!r}: it listens on "
                     f"{LOOPBACK} (this computer) only")


def _static(name: str) -> bytes:
    return resources.files("festvis.annotate").joinpath("static", name).read_bytes()


def image_size(path: Path) -> tuple[int, int]:
    """(width, height) of a photo, upright (EXIF orientation applied); InputError if not one."""
    from ..individualize.photos import photo_size

    return photo_size(path)


class AnnotationServer:
    """Serve the annotation page for two photos and save what the user marks.

    Parameters
    ----------
    front, profile
        The photos.
    output
        The landmark file to write (read first, if it exists, to resume).
    config
        The page's configuration without the photos: ``points`` (the steps), ``diagram``,
        ``side``, and optionally ``initial`` landmarks; see
        :func:`festvis.annotate.page_config`.
    save
        Called with the posted document; validates it and writes ``output``; returns a
        short message for the page. Raise :class:`FestvisError` to reject the document.
    host, port
        Where to listen (``port=0``: any free port).
    """

    def __init__(self, front: Path, profile: Path, output: Path, config: dict[str, Any],
                 save: Callable[[dict[str, Any]], str], *, host: str = LOOPBACK,
                 port: int = 0) -> None:
        bind = check_bind_address(host)
        self.front, self.profile, self.output = Path(front), Path(profile), Path(output)
        photos = {}
        for view, path in (("front", self.front), ("profile", self.profile)):
            ctype = IMAGE_TYPES.get(path.suffix.lower())
            if ctype is None:
                raise InputError(f"photo must be one of {', '.join(sorted(IMAGE_TYPES))}",
                                 file=path)
            size = image_size(path)
            photos[view] = {"url": f"/photo/{view}", "size": list(size), "name": path.name}
        self._photo_types = {"/photo/front": (self.front, IMAGE_TYPES[self.front.suffix.lower()]),
                             "/photo/profile": (self.profile,
                                                IMAGE_TYPES[self.profile.suffix.lower()])}
        self.token = secrets.token_urlsafe(24)
        self.config = dict(config, photos=photos, output=str(self.output), token=self.token)
        self._save = save
        self._files = {route: (_static(name), ctype) for route, (name, ctype)
                       in STATIC_FILES.items()}
        self.saved = threading.Event()
        self.save_count = 0
        try:
            self.httpd = ThreadingHTTPServer((bind, port), self._handler_class())
        except OSError as exc:
            raise UsageError(f"cannot listen on {bind}:{port}: {exc.strerror}") from None
        self.httpd.daemon_threads = True
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------------ control
    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self.httpd.server_address[1])

    @property
    def url(self) -> str:
        """The page's address."""
        return f"http://{LOOPBACK}:{self.port}/"

    def start(self) -> AnnotationServer:
        """Serve in a background thread (returns at once)."""
        self._thread = threading.Thread(target=self.httpd.serve_forever, daemon=True,
                                        name="festvis-annotate")
        self._thread.start()
        return self

    def serve_forever(self) -> None:
        """Serve in this thread until :meth:`shutdown` (or KeyboardInterrupt)."""
        self.httpd.serve_forever()

    def shutdown(self) -> None:
        """Stop serving and close the socket."""
        if self._thread is not None:
            self.httpd.shutdown()
            self._thread.join(timeout=5)
            self._thread = None
        self.httpd.server_close()

    def __enter__(self) -> AnnotationServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.shutdown()

    # ------------------------------------------------------------------ requests
    def _handler_class(self) -> type[BaseHTTPRequestHandler]:  # noqa: C901 - split pending (issue 12), after issue 18's edits
        server = self

        class Handler(BaseHTTPRequestHandler):
            server_version = "festvis-annotate"
            sys_version = ""

            def log_message(self, format: str, *args: Any) -> None:  # quiet
                pass

            def _send(self, status: int, body: bytes, ctype: str = "text/plain; charset=utf-8",
                      head: bool = False) -> None:
                self.send_response(status)
                self.send_header("Content-Type", ctype)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.send_header("X-Content-Type-Options", "nosniff")
                self.send_header("Content-Security-Policy",
                                 "default-src 'self'; img-src 'self'; connect-src 'self'")
                self.end_headers()
                if not head:
                    self.wfile.write(body)

            def _json(self, status: int, obj: Any) -> None:
                self._send(status, json.dumps(obj).encode(), "application/json")

            def _route(self) -> str | None:
                """The request path if the Host is ours, else None (after answering 403)."""
                host = self.headers.get("Host", "")
                if host not in (f"{LOOPBACK}:{server.port}", f"localhost:{server.port}"):
                    self._send(HTTPStatus.FORBIDDEN, b"forbidden\n")
                    return None
                target = self.path
                if not target.startswith("/"):
                    target = urlsplit(target).path or "/"
                return target.split("?", 1)[0].split("#", 1)[0]

            def _get(self, head: bool) -> None:
                path = self._route()
                if path is None:
                    return
                if path in server._files:
                    body, ctype = server._files[path]
                    self._send(HTTPStatus.OK, body, ctype, head)
                elif path in server._photo_types:
                    file, ctype = server._photo_types[path]
                    try:
                        body = file.read_bytes()
                    except OSError:
                        self._send(HTTPStatus.NOT_FOUND, b"not found\n", head=head)
                        return
                    self._send(HTTPStatus.OK, body, ctype, head)
                elif path == "/api/config":
                    self._send(HTTPStatus.OK, json.dumps(server.config).encode(),
                               "application/json", head)
                else:
                    self._send(HTTPStatus.NOT_FOUND, b"not found\n", head=head)

            def do_GET(self) -> None:
                self._get(head=False)

            def do_HEAD(self) -> None:
                self._get(head=True)

            def do_POST(self) -> None:
                path = self._route()
                if path is None:
                    return
                if path != "/api/save":
                    self._send(HTTPStatus.NOT_FOUND, b"not found\n")
                    return
                # as bytes: a header may hold any Latin-1 character (str needs ASCII)
                given = self.headers.get("X-Festvis-Token", "").encode("utf-8",
                                                                       "surrogateescape")
                if not secrets.compare_digest(given, server.token.encode("utf-8")):
                    self._json(HTTPStatus.FORBIDDEN, {"ok": False, "error": "bad session token"})
                    return
                try:
                    length = int(self.headers.get("Content-Length", "-1"))
                except ValueError:
                    length = -1
                if not 0 <= length <= MAX_BODY:
                    self._json(HTTPStatus.BAD_REQUEST, {"ok": False, "error": "bad length"})
                    return
                try:
                    doc = json.loads(self.rfile.read(length).decode("utf-8"))
                    message = server._save(doc)
                except (UnicodeDecodeError, json.JSONDecodeError):
                    self._json(HTTPStatus.BAD_REQUEST, {"ok": False, "error": "not JSON"})
                    return
                except RecursionError:
                    self._json(HTTPStatus.BAD_REQUEST,
                               {"ok": False, "error": "JSON nested too deeply"})
                    return
                except FestvisError as exc:
                    self._json(HTTPStatus.BAD_REQUEST, {"ok": False, "error": str(exc)})
                    return
                server.save_count += 1
                server.saved.set()
                self._json(HTTPStatus.OK, {"ok": True, "message": message})

            def do_PUT(self) -> None:
                self._send(HTTPStatus.NOT_FOUND, b"not found\n")

            def do_DELETE(self) -> None:
                self._send(HTTPStatus.NOT_FOUND, b"not found\n")

        return Handler
