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
from dataclasses import dataclass, field
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from typing import Any, cast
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


@dataclass
class _Session:
    """What one annotation session serves and where it saves: the request handler's state.

    The handler class is defined once at module level and reads everything that differs
    between sessions from here (via :class:`_SessionHTTPServer`), rather than closing over
    the :class:`AnnotationServer`.

    Attributes
    ----------
    files
        Static route -> (body, content type).
    photos
        Photo route -> (photo file, content type); read on each request.
    config
        The page's configuration, served as ``/api/config``.
    token
        The per-session token a save must carry in ``X-Festvis-Token``.
    save
        Validates and writes a posted document; returns the page's message.
    saved
        Set after the first successful save.
    save_count
        Number of successful saves.
    """

    files: dict[str, tuple[bytes, str]]
    photos: dict[str, tuple[Path, str]]
    config: dict[str, Any]
    token: str
    save: Callable[[dict[str, Any]], str]
    saved: threading.Event = field(default_factory=threading.Event)
    save_count: int = 0


class _SessionHTTPServer(ThreadingHTTPServer):
    """A threading HTTP server that carries its :class:`_Session` for the handler."""

    def __init__(self, address: tuple[str, int], session: _Session) -> None:
        self.session = session
        super().__init__(address, _Handler)


class _Handler(BaseHTTPRequestHandler):
    """The annotation page's request handler: a fixed set of routes, loopback Host only."""

    server_version = "festvis-annotate"
    sys_version = ""

    @property
    def _session(self) -> _Session:
        """This request's session state."""
        return cast(_SessionHTTPServer, self.server).session

    def log_message(self, format: str, *args: Any) -> None:  # quiet
        pass

    def _send(self, status: int, body: bytes, ctype: str = "text/plain; charset=utf-8",
              head: bool = False) -> None:
        """Answer with ``body`` and the no-cache, no-sniff, same-origin-only headers."""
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
        """Answer with ``obj`` as JSON."""
        self._send(status, json.dumps(obj).encode(), "application/json")

    def _route(self) -> str | None:
        """The request path if the Host is ours, else None (after answering 403)."""
        port = self.server.server_address[1]
        host = self.headers.get("Host", "")
        if host not in (f"{LOOPBACK}:{port}", f"localhost:{port}"):
            self._send(HTTPStatus.FORBIDDEN, b"forbidden\n")
            return None
        target = self.path
        if not target.startswith("/"):
            target = urlsplit(target).path or "/"
        return target.split("?", 1)[0].split("#", 1)[0]

    def _get(self, head: bool) -> None:
        """Answer GET or HEAD: a static file, a photo, the configuration, or 404."""
        path = self._route()
        if path is None:
            return
        session = self._session
        if path in session.files:
            body, ctype = session.files[path]
            self._send(HTTPStatus.OK, body, ctype, head)
        elif path in session.photos:
            file, ctype = session.photos[path]
            try:
                body = file.read_bytes()
            except OSError:
                self._send(HTTPStatus.NOT_FOUND, b"not found\n", head=head)
                return
            self._send(HTTPStatus.OK, body, ctype, head)
        elif path == "/api/config":
            self._send(HTTPStatus.OK, json.dumps(session.config).encode(),
                       "application/json", head)
        else:
            self._send(HTTPStatus.NOT_FOUND, b"not found\n", head=head)

    def do_GET(self) -> None:
        self._get(head=False)

    def do_HEAD(self) -> None:
        self._get(head=True)

    def _token_ok(self) -> bool:
        """Whether the request carries this session's token (compared in constant time)."""
        # as bytes: a header may hold any Latin-1 character (str needs ASCII)
        given = self.headers.get("X-Festvis-Token", "").encode("utf-8", "surrogateescape")
        return secrets.compare_digest(given, self._session.token.encode("utf-8"))

    def _content_length(self) -> int:
        """The request's ``Content-Length``, or -1 if missing or not a number."""
        try:
            return int(self.headers.get("Content-Length", "-1"))
        except ValueError:
            return -1

    def _save_body(self, length: int) -> tuple[bool, Any]:
        """Read, parse and save the posted document.

        Returns
        -------
        (True, message) once saved; (False, None) after answering 400.
        """
        try:
            doc = json.loads(self.rfile.read(length).decode("utf-8"))
            return True, self._session.save(doc)
        except (UnicodeDecodeError, json.JSONDecodeError):
            self._json(HTTPStatus.BAD_REQUEST, {"ok": False, "error": "not JSON"})
        except RecursionError:
            self._json(HTTPStatus.BAD_REQUEST, {"ok": False, "error": "JSON nested too deeply"})
        except FestvisError as exc:
            self._json(HTTPStatus.BAD_REQUEST, {"ok": False, "error": str(exc)})
        return False, None

    def do_POST(self) -> None:
        """Save the landmarks posted to ``/api/save`` (with the session token)."""
        path = self._route()
        if path is None:
            return
        if path != "/api/save":
            self._send(HTTPStatus.NOT_FOUND, b"not found\n")
            return
        if not self._token_ok():
            self._json(HTTPStatus.FORBIDDEN, {"ok": False, "error": "bad session token"})
            return
        length = self._content_length()
        if not 0 <= length <= MAX_BODY:
            self._json(HTTPStatus.BAD_REQUEST, {"ok": False, "error": "bad length"})
            return
        saved, message = self._save_body(length)
        if not saved:
            return
        session = self._session
        session.save_count += 1
        session.saved.set()
        self._json(HTTPStatus.OK, {"ok": True, "message": message})

    def do_PUT(self) -> None:
        self._send(HTTPStatus.NOT_FOUND, b"not found\n")

    def do_DELETE(self) -> None:
        self._send(HTTPStatus.NOT_FOUND, b"not found\n")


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
        photo_types = {"/photo/front": (self.front, IMAGE_TYPES[self.front.suffix.lower()]),
                       "/photo/profile": (self.profile, IMAGE_TYPES[self.profile.suffix.lower()])}
        self.token = secrets.token_urlsafe(24)
        self.config = dict(config, photos=photos, output=str(self.output), token=self.token)
        files = {route: (_static(name), ctype) for route, (name, ctype) in STATIC_FILES.items()}
        self._session = _Session(files=files, photos=photo_types, config=self.config,
                                 token=self.token, save=save)
        self.saved = self._session.saved
        try:
            self.httpd = _SessionHTTPServer((bind, port), self._session)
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
    def save_count(self) -> int:
        """Number of documents saved so far."""
        return self._session.save_count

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
