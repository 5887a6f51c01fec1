"""The editor's web server: the standard library's ``http.server`` on
127.0.0.1, one page (``static/``) and the JSON API of ``api``.

A server on 127.0.0.1 is reachable by every web page the user has open,
so, as Jupyter does, every request must pass three checks before anything
else is looked at:

1. ``Host`` is this server's own, ``127.0.0.1:PORT`` or ``localhost:PORT``:
   a page on another name that resolves to 127.0.0.1 (DNS rebinding) is refused;
2. an ``Origin`` (or ``Sec-Fetch-Site: cross-site``), when the browser sends
   one, is this server's own: a cross-site POST or fetch is refused;
3. the token, a random ``secrets.token_urlsafe`` made at start and printed in
   the URL, comes with it: as ``?token=`` (the page; the page's own links to
   its script and style sheet are served with it, and the animation's address
   carries it) or the ``X-ACME-Token`` header (the page's API calls).  No
   cookie: a cookie for 127.0.0.1 would go to every other server on
   127.0.0.1, whatever its port.  A fetch the browser marks ``Sec-Fetch-Site:
   same-site`` or ``cross-site`` (a page on another port or site) is refused too.

A POST must also be ``application/json`` (a cross-site form cannot send it
without a preflight, which this server never answers).  Refusals are 403
with a one-line reason; no response carries CORS headers, and each carries
a content security policy that lets the page load nothing from outside.
"""

import hmac
import json
import os
import re
import secrets
import sys
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs

from .edits import Refused
from .limits import TimeLimit

STATIC_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "static")
STATIC = {"/": ("index.html", "text/html; charset=utf-8"), "/index.html": ("index.html", "text/html; charset=utf-8"),
          "/app.js": ("app.js", "text/javascript; charset=utf-8"), "/style.css": ("style.css", "text/css; charset=utf-8")}
HEADERS = {
    "Content-Security-Policy": "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
                               "connect-src 'self'; form-action 'none'; frame-ancestors 'none'; base-uri 'none'",
    "X-Content-Type-Options": "nosniff", "X-Frame-Options": "DENY", "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store", "Cross-Origin-Resource-Policy": "same-origin",
}
MAX_BODY = 4_000_000
LENGTH_RE = re.compile(r"^[0-9]{1,12}$")
GET_ROUTES = {"/api/scene": "load", "/api/files": "files", "/api/new": "new", "/api/run": "run_status"}
POST_ROUTES = {"/api/edit": "edit", "/api/template": "template", "/api/lattice": "lattice", "/api/check": "check",
               "/api/save": "save", "/api/run": "run", "/api/run/stop": "run_stop"}


class EditorServer(ThreadingHTTPServer):
    """The HTTP server of one ``api.Editor``, bound to 127.0.0.1 (``port`` 0: a free one)."""

    daemon_threads = True

    def __init__(self, editor, port=0, token=None):
        super().__init__(("127.0.0.1", port), Handler)
        self.editor = editor
        self.token = token or secrets.token_urlsafe(24)
        self.port = self.server_address[1]
        self.hosts = {f"127.0.0.1:{self.port}", f"localhost:{self.port}"}
        self.origins = {f"http://{host}" for host in self.hosts}

    @property
    def url(self):
        return f"http://127.0.0.1:{self.port}/?token={self.token}"

    def handle_error(self, request, client_address):
        """socketserver's hook for what a handler let through: nothing for a client
        that hung up or went quiet, one line (no traceback) for anything else."""
        exc = sys.exc_info()[1]
        if isinstance(exc, (ConnectionError, TimeoutError)):
            return
        sys.stderr.write(f"acme-edit: a request failed: {type(exc).__name__}: {exc}\n")


class Handler(BaseHTTPRequestHandler):
    """One request: the checks, then a static file or an API call."""

    server_version = "acme-edit"
    sys_version = ""
    timeout = 60                                # a client that stops sending mid-request lets go of its thread

    def log_message(self, format, *args):      # quiet: the console shows the URL line and errors only
        pass

    def do_GET(self):
        self._dispatch("GET")

    def do_POST(self):
        self._dispatch("POST")

    def do_PUT(self):
        self._send_json(405, {"error": "method not allowed"})

    do_DELETE = do_PATCH = do_OPTIONS = do_PUT

    # -- the checks --------------------------------------------------------------------
    def _token_given(self, query):
        return query.get("token", [None])[0] or self.headers.get("X-ACME-Token")

    def _guard(self, query):
        server = self.server
        host = self.headers.get("Host")
        if host not in server.hosts:
            raise Refused(403, f"refused: Host '{host}' is not this server's (127.0.0.1:{server.port})")
        origin = self.headers.get("Origin")
        if origin is not None and origin not in server.origins:
            raise Refused(403, f"refused: a request from another origin ({origin})")
        if self.headers.get("Sec-Fetch-Site") in ("same-site", "cross-site"):
            raise Refused(403, f"refused: a {self.headers['Sec-Fetch-Site']} request (from another page)")
        given = self._token_given(query)
        if not given or not hmac.compare_digest(given.encode(), server.token.encode()):
            raise Refused(403, "refused: this needs the token of the URL acme-edit printed (?token=...)")

    # -- answering ---------------------------------------------------------------------
    def end_headers(self):
        """Every answer's headers end with ``HEADERS``: ours and http.server's own error pages."""
        for key, value in HEADERS.items():
            self.send_header(key, value)
        super().end_headers()

    def send_error(self, code, message=None, explain=None):
        """http.server's own refusals (a bad request line 400, headers too long 431,
        an unknown method 501, an HTTP version 505) as this server's: JSON, with
        ``HEADERS``, and a status line even to a request too broken to have a version."""
        if self.request_version == "HTTP/0.9":
            self.request_version = "HTTP/1.0"
        self.close_connection = True
        self._reply(code, {"error": message or self.responses.get(code, ("refused",))[0]})

    def _send(self, status, body, content_type):
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _send_json(self, status, data):
        self._send(status, json.dumps(data, allow_nan=False).encode("utf-8"), "application/json")

    def _reply(self, status, data):
        """An answer that may find the client gone: then nothing (no traceback)."""
        try:
            self._send_json(status, data)
        except OSError:
            self.close_connection = True

    def _body(self):
        if (self.headers.get("Content-Type") or "").split(";")[0].strip() != "application/json":
            raise Refused(415, "a POST body must be application/json")
        given = self.headers.get("Content-Length")
        if given is None:
            raise Refused(411, "a POST needs a Content-Length")
        if not LENGTH_RE.match(given.strip()):
            raise Refused(400, f"bad Content-Length '{given[:40]}' (a whole number of bytes)")
        length = int(given.strip())
        if length > MAX_BODY:
            raise Refused(413, f"request body over {MAX_BODY} bytes")
        try:
            body = json.loads(self.rfile.read(length) or b"{}")
        except (ValueError, UnicodeDecodeError):
            raise Refused(400, "the body is not JSON") from None
        if not isinstance(body, dict):
            raise Refused(400, "the body must be a JSON object")
        return body

    def _static(self, path):
        name, content_type = STATIC[path]
        with open(os.path.join(STATIC_DIR, name), "rb") as handle:
            data = handle.read()
        if name == "index.html":                # its own files, with the token
            token = self.server.token.encode()
            for link in (b'src="app.js', b'href="style.css'):
                data = data.replace(link + b'"', link + b"?token=" + token + b'"')
        self._send(200, data, content_type)

    def _animation(self):
        path = self.server.editor.runner.animation()
        try:
            with open(path, "rb") as handle:
                data = handle.read()
        except OSError:
            raise Refused(404, "the run's animation is not there (removed?)") from None
        self._send(200, data, "image/gif")

    def _dispatch(self, method):
        try:
            path, _, query = self.path.partition("?")
            path, query = path.partition("#")[0], parse_qs(query.partition("#")[0])
            self._guard(query)
            if ".." in path.split("/") or "//" in path or not path.startswith("/"):
                raise Refused(403, "refused: '..' or '//' in a path")
            editor = self.server.editor
            if method == "GET" and path in STATIC:
                return self._static(path)
            if method == "GET" and path == "/api/run/animation.gif":
                return self._animation()
            routes = GET_ROUTES if method == "GET" else POST_ROUTES
            if path not in routes:
                raise Refused(404, f"no such page: {path}")
            arg = {k: v[0] for k, v in query.items() if k != "token"} if method == "GET" else self._body()
            self._send_json(200, editor.call(routes[path], arg))
        except Refused as exc:
            self._reply(exc.status, dict(exc.extra, error=exc.message))
        except ConnectionError:                     # the client hung up
            self.close_connection = True
        except TimeLimit:                           # Editor.call answers these; one that slipped past it
            self._reply(503, {"error": "the request was stopped (the editor's time limit)"})
        except Exception as exc:                    # a bug: one line on the console, the page told less
            where = f"{self.command} {self.path.partition('?')[0]}"
            sys.stderr.write(f"acme-edit: internal error in {where}: {type(exc).__name__}: {exc}\n")
            self._reply(500, {"error": f"internal error in {where} ({type(exc).__name__}); acme-edit's "
                                       "console says more"})
