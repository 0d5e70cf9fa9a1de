"""The Starlette application: the page, its static files and the websocket, behind an optional token.

On loopback (the default) no token is needed, but the Host must be a loopback name; on any other address
every request and websocket must carry the session token (``?token=...`` once, then an HttpOnly cookie),
or gets 403. A websocket from another origin (a page elsewhere trying to talk to the study) is refused too.
Everything shown is built in the browser with ``textContent``; the one template is autoescaped.
"""

from __future__ import annotations

import asyncio
import contextlib
import secrets
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

import jinja2
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import HTMLResponse, PlainTextResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.types import ASGIApp, Message, Receive, Scope, Send
from starlette.websockets import WebSocket

from study.web.hub import Hub

HERE = Path(__file__).parent
COOKIE = "study_token"
LOOPBACK = frozenset({"127.0.0.1", "localhost", "::1"})
SECURITY_HEADERS = {
    "content-security-policy": "default-src 'self'; img-src 'self' blob: data:; connect-src 'self'; "
                               "style-src 'self'; script-src 'self'; object-src 'none'; base-uri 'none'; "
                               "frame-ancestors 'none'",
    "x-content-type-options": "nosniff",
    "referrer-policy": "no-referrer",
    "cache-control": "no-store",
}


def needs_token(host: str) -> bool:
    """Whether the server on ``host`` must require a session token (anything but loopback)."""
    return host not in LOOPBACK


class TokenGate:
    """ASGI middleware: refuse (403) requests and websockets without the session token."""

    def __init__(self, app: ASGIApp, token: str | None) -> None:
        self.app = app
        self.token = token

    def _presented(self, scope: Scope) -> tuple[str | None, bool]:
        """(the token presented, whether it came in the query string)."""
        query = parse_qs(scope.get("query_string", b"").decode("latin-1")).get("token")
        if query:
            return query[0], True
        for name, value in scope.get("headers", []):
            if name == b"cookie":
                for part in value.decode("latin-1").split(";"):
                    key, _, val = part.strip().partition("=")
                    if key == COOKIE:
                        return val, False
        return None, False

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket") or self.token is None:
            await self.app(scope, receive, send)
            return
        presented, in_query = self._presented(scope)
        if presented is None or not secrets.compare_digest(presented.encode(), self.token.encode()):
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008})  # before accept: HTTP 403
            else:
                await PlainTextResponse("403: this study page needs its session token", 403)(scope, receive, send)
            return
        if not in_query or scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def send_with_cookie(message: Message) -> None:
            if message["type"] == "http.response.start":
                cookie = f"{COOKIE}={self.token}; HttpOnly; SameSite=Strict; Path=/"
                message["headers"] = [*message.get("headers", []), (b"set-cookie", cookie.encode())]
            await send(message)

        await self.app(scope, receive, send_with_cookie)


class LoopbackHosts:
    """ASGI middleware for a loopback server without token: refuse (403) a Host that is not loopback.

    A page elsewhere whose name is made to resolve to 127.0.0.1 (DNS rebinding) would otherwise be
    "same origin" with the study page.
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] in ("http", "websocket"):
            host = dict(scope.get("headers", [])).get(b"host", b"").decode("latin-1")
            name = urlsplit(f"//{host}").hostname or ""
            if name not in LOOPBACK:
                if scope["type"] == "websocket":
                    await send({"type": "websocket.close", "code": 1008})
                else:
                    await PlainTextResponse("403: not a loopback address", 403)(scope, receive, send)
                return
        await self.app(scope, receive, send)


class SecurityHeaders:
    """ASGI middleware: the same protective headers on every HTTP response."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                message["headers"] = [*message.get("headers", []),
                                      *((k.encode(), v.encode()) for k, v in SECURITY_HEADERS.items())]
            await send(message)

        await self.app(scope, receive, send_with_headers)


def same_origin(ws: WebSocket) -> bool:
    """A browser's websocket must come from our own page (no Origin: not a browser, allowed)."""
    origin = ws.headers.get("origin")
    return origin is None or urlsplit(origin).netloc == ws.headers.get("host")


def make_app(hub: Hub, token: str | None, title: str = "Study") -> ASGIApp:
    """The participant's web application around ``hub``."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(HERE / "templates"), autoescape=True)
    page = env.get_template("index.html")

    async def index(request: Request) -> Response:
        return HTMLResponse(page.render(title=title))

    async def websocket(ws: WebSocket) -> None:
        if not same_origin(ws):
            await ws.close(code=1008)
            return
        await ws.accept()
        hub.loop = asyncio.get_running_loop()
        conn = hub.attach(ws)

        sender = asyncio.create_task(hub.pump(conn))
        try:
            while not conn.closed:
                message = await ws.receive()
                if message["type"] == "websocket.disconnect":
                    break
                text = message.get("text")
                if text is None:
                    hub.ignore(conn, "a binary message")
                else:
                    hub.receive(conn, text)
        except Exception as exc:  # a broken connection must never reach the session
            hub.ignore(conn, f"connection error: {type(exc).__name__}")
        finally:
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await sender
            hub.detach(conn)

    routes = [Route("/", index), WebSocketRoute("/ws", websocket),
              Mount("/static", StaticFiles(directory=HERE / "static"), name="static")]
    app: ASGIApp = Starlette(routes=routes)
    app = TokenGate(app, token) if token is not None else LoopbackHosts(app)
    return SecurityHeaders(app)
