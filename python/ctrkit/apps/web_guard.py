"""Who may talk to the teleoperation page: only a page of its own origin that
knows the run's secret token (as Jupyter does).

The viewer's web server (viser) accepts any ``Origin`` and ``Host`` on its
WebSocket, so any web page the surgeon's browser opens could drive the robot
(cross-site WebSocket hijacking), and a DNS-rebinding name could reach it. viser
has no hook for this: its server hands a ``process_request`` callback to
``websockets.asyncio.server.serve``. :func:`guarded` wraps that callback while
one ``ViserServer`` is being built (and only then), so every HTTP request and
every WebSocket handshake of that server passes :meth:`WebGuard.check` first:

* ``Host`` must be the server's own loopback address and port
  (127.0.0.1, localhost or [::1]): DNS rebinding is refused;
* the page (``/``) needs ``?token=<token>``; it answers with the page and an
  HttpOnly, SameSite=Strict cookie holding the token;
* a WebSocket handshake needs ``Origin: http://<the Host>`` and that cookie
  (a foreign page sends neither the right Origin nor, SameSite, the cookie).

Refusals are HTTP 403 with a one-line reason, counted in ``refused``.
"""

from __future__ import annotations

import contextlib
import http
import secrets
import threading
from http.cookies import SimpleCookie
from urllib.parse import parse_qs, urlsplit

__all__ = ["WebGuard", "guarded"]

_LOOPBACK = ("127.0.0.1", "localhost", "[::1]")


class WebGuard:
    """Admits a viewer connection only from its own origin (loopback Host and Origin) carrying the per-run secret token; counts what it refused, by reason."""
    def __init__(self, token: str | None = None):
        self.token = token or secrets.token_urlsafe(24)
        self.refused: dict = {}
        self._lock = threading.Lock()

    def cookie_name(self, port: int) -> str:
        """Name of the cookie that carries the token after the first page load, one per port."""
        return f"ctrkit_teleop_{port}"

    def url(self, port: int, host: str = "127.0.0.1") -> str:
        """The URL to open, token included (printed when the viewer starts)."""
        return f"http://{host}:{port}/?token={self.token}"

    def _refuse(self, reason: str):
        from websockets.datastructures import Headers
        from websockets.http11 import Response

        with self._lock:
            self.refused[reason] = self.refused.get(reason, 0) + 1
        body = f"ctrkit teleop: refused ({reason}); open the URL printed when the viewer started\n".encode()
        return Response(http.HTTPStatus.FORBIDDEN, "Forbidden",
                        Headers({"Content-Type": "text/plain; charset=utf-8", "Content-Length": str(len(body))}), body)

    def _has_token(self, value: str | None) -> bool:
        return value is not None and secrets.compare_digest(value.encode(), self.token.encode())

    def check(self, connection, request, inner):
        """process_request for websockets: a refusal Response, or what `inner` (viser's) says."""
        port = connection.local_address[1]
        hosts = request.headers.get_all("Host")
        host = hosts[0] if len(hosts) == 1 else ""  # exactly one Host header
        if host not in {f"{h}:{port}" for h in _LOOPBACK}:
            return self._refuse("foreign Host")
        cookies = SimpleCookie()
        with contextlib.suppress(Exception):
            cookies.load(request.headers.get("Cookie", ""))
        morsel = cookies.get(self.cookie_name(port))
        has_cookie = self._has_token(morsel.value if morsel else None)
        if any(v.lower() == "websocket" for v in request.headers.get_all("Upgrade")):
            if request.headers.get_all("Origin") != [f"http://{host}"]:
                return self._refuse("foreign Origin")
            if not has_cookie:
                return self._refuse("no token")
            return inner(connection, request) if inner else None
        url = urlsplit(request.path)
        token = parse_qs(url.query).get("token", [None])[0]
        has_token = self._has_token(token)
        if url.path in ("", "/", "/index.html") and not (has_token or has_cookie):
            return self._refuse("no token")
        response = inner(connection, request) if inner else None
        if has_token and response is not None:
            response.headers["Set-Cookie"] = (f"{self.cookie_name(port)}={self.token}; Path=/; HttpOnly; "
                                              "SameSite=Strict")
        return response


@contextlib.contextmanager
def guarded(guard: WebGuard):
    """While active, websockets servers started in this process pass `guard`
    first. Use it around ``viser.ViserServer(...)`` only; it checks on exit that
    the server did start through the wrapped call (else it raises)."""
    import websockets.asyncio.server as ws_server

    original = ws_server.serve
    installed = []

    def serve(*args, process_request=None, **kwargs):
        inner = process_request
        installed.append(True)
        return original(*args, process_request=lambda c, r: guard.check(c, r, inner), **kwargs)

    ws_server.serve = serve
    try:
        yield guard
    finally:
        ws_server.serve = original
    if not installed:
        raise RuntimeError("the viewer's web server did not start through websockets.asyncio.server.serve: "
                           "the origin and token checks are not installed (viser changed?); refusing to run")
