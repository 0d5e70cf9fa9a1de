"""Where the websocket handler (the server's asyncio thread) and the session loop (the main thread) meet.

The session thread shows pages (`Hub.show`), sends frames (`Hub.send_frame`, dropped rather than queued
when the browser falls behind), blocks for the participant's answers (`Hub.wait`) and, before the
server stops, for the last page to be written (`Hub.flush`). The websocket
handler attaches connections (the newest wins and gets the current page at once), and hands over
every message after `parse_client_message` has checked it; anything malformed is logged and ignored.
Keys held are kept as one ``(event id, keys)`` tuple, so the session reads them in a single step.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import json
import logging
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from study.protocol_errors import describe_errors, dotted
from study.session import StudyInterrupted

log = logging.getLogger("study.web")

MAX_MESSAGE = 32_768  # characters; a full TLX submission is ~1 KB
MAX_KEYS = 16
MAX_SAMPLES = 64
MAX_PENDING_FRAMES = 4  # more waiting to be sent: the browser is behind, drop the new frame
MAX_REPORTED = 20_000  # samples kept per kind for the running episode (a 1000-step round reports ~1000)
MAX_INBOX = 64  # answers waiting for the session; more are a flood, dropped
ACTIONS = ("continue", "start", "next", "done")
REPORTS = frozenset({"latency", "frames"})  # the page's measurements: key event -> frame shown; frame arrivals
WAIT_POLL_S = 0.2
LOGGED_PER_CONNECTION = 10


class ClientMessageError(ValueError):
    """A message from the browser that is not one the interface sends."""


class _Message(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class _Keys(_Message):
    type: Literal["keys"]
    id: int = Field(ge=0, le=2**53)
    keys: list[Annotated[str, Field(min_length=1, max_length=24)]] = Field(max_length=MAX_KEYS)


class _Action(_Message):
    type: Literal["action"]
    seq: int = Field(ge=0, le=2**53)
    action: Literal[ACTIONS]  # type: ignore[valid-type]


class _Tlx(_Message):
    type: Literal["tlx"]
    seq: int = Field(ge=0, le=2**53)
    answers: Any = None  # checked by study.tlx, which names every bad item back to the page


class _Report(_Message):
    type: Literal["latency", "frames"]
    run: str = Field(max_length=32)
    samples: list[Annotated[float, Field(ge=0, le=60_000)]] = Field(max_length=MAX_SAMPLES)


class _ByType(_Message):
    """Where the error wording finds each message type's fields (an error's loc starts with the type)."""

    keys: _Keys
    action: _Action
    tlx: _Tlx
    latency: _Report
    frames: _Report


_CLIENT_MESSAGE: TypeAdapter[Any] = TypeAdapter(
    Annotated[_Keys | _Action | _Tlx | _Report, Field(discriminator="type")])


def parse_client_message(text: str) -> dict[str, Any]:
    """The checked message; `ClientMessageError` saying where and what is wrong otherwise."""
    if len(text) > MAX_MESSAGE:
        raise ClientMessageError(f"message of {len(text)} characters (at most {MAX_MESSAGE})")
    try:
        msg = _CLIENT_MESSAGE.validate_json(text)
    except ValidationError as exc:
        worded = [f"{dotted(loc) or 'message'}: {why}" for loc, why, _ in describe_errors(exc, _ByType)]
        raise ClientMessageError("; ".join(worded[:3])) from None
    out = msg.model_dump()
    if msg.type == "keys":
        out["keys"] = frozenset(msg.keys)
    return out


@dataclass(eq=False)
class Connection:
    """One browser tab's websocket: what is waiting to be sent to it."""

    ws: Any
    outbox: asyncio.Queue
    number: int
    ignored: int = 0
    closed: bool = False


@dataclass
class Hub:
    """Shared state of the interface; see the module docstring for who calls what."""

    notify: Callable[[str], None] = lambda text: None
    loop: asyncio.AbstractEventLoop | None = None
    generation: int = 0  # changes whenever a connection comes or goes
    keys: tuple[int, frozenset[str]] = (0, frozenset())
    end_request: int | None = None  # seq of the episode page on which "I'm done" was pressed
    stopped: threading.Event = field(default_factory=threading.Event)
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _conn: Connection | None = None
    _connections: int = 0
    _page: dict[str, Any] | None = None
    _seq: int = 0
    _inbox: queue.Queue = field(default_factory=lambda: queue.Queue(MAX_INBOX))
    _reports: dict[tuple[str, str], list[float]] = field(default_factory=dict)

    # ------------------------------------------------------------------ the session thread

    @property
    def connected(self) -> bool:
        return self._conn is not None

    def show(self, page: dict[str, Any]) -> int:
        """Make ``page`` the current page (sent now, and again to any browser that connects); its seq."""
        with self._lock:
            self._seq += 1
            self._page = {"type": "page", **page, "seq": self._seq}
            self.end_request = None
            text = json.dumps(self._page)
            self._post(self._conn, text)
            return self._seq

    def send(self, message: dict[str, Any]) -> None:
        """A message for the browser that is connected now (not kept for later ones)."""
        with self._lock:
            self._post(self._conn, json.dumps(message))

    def send_frame(self, data: bytes) -> bool:
        """Send one frame, unless no browser is connected or it is behind; whether it was queued."""
        conn = self._conn
        if conn is None or conn.outbox.qsize() >= MAX_PENDING_FRAMES:
            return False
        self._post(conn, data)
        return True

    def wait(self, seq: int, types: frozenset[str]) -> dict[str, Any]:
        """Block until the participant answers page ``seq`` with a message of one of ``types``."""
        while True:
            if self.stopped.is_set():
                raise StudyInterrupted("the participant's web server stopped")
            try:
                msg = self._inbox.get(timeout=WAIT_POLL_S)
            except queue.Empty:
                continue
            if msg["seq"] == seq and msg["type"] in types:
                return msg

    def take_reports(self, kind: str, run: str) -> list[float]:
        """The samples of ``kind`` ("latency", "frames") the browser reported for episode run ``run`` (removed)."""
        with self._lock:
            return self._reports.pop((kind, run), [])

    def flush(self, timeout: float = 5.0) -> bool:
        """Wait (at most ``timeout``) until everything queued for the connected browser so far is written
        to its socket; whether it was (False: no browser, or it went away meanwhile)."""
        conn, loop = self._conn, self.loop
        if conn is None or loop is None or loop.is_closed():
            return False
        # Scheduled behind the puts `_post` has handed to the loop, so the join waits for those too.
        try:
            done = asyncio.run_coroutine_threadsafe(conn.outbox.join(), loop)
        except RuntimeError:  # the loop closed meanwhile
            return False
        try:
            done.result(timeout)
        except (concurrent.futures.TimeoutError, concurrent.futures.CancelledError):
            done.cancel()
            return False
        return True

    def _post(self, conn: Connection | None, item: str | bytes | None) -> None:
        if conn is not None and self.loop is not None and not self.loop.is_closed():
            with contextlib.suppress(RuntimeError):  # the loop closed meanwhile: the server is stopping
                self.loop.call_soon_threadsafe(conn.outbox.put_nowait, item)

    # ------------------------------------------------------------------ the websocket handler (asyncio)

    @staticmethod
    async def pump(conn: Connection) -> None:
        """Write what is queued for ``conn`` to its websocket until the end marker (None), which closes it.
        Each item counts as done once written, which is what `flush` waits for."""
        while True:
            item = await conn.outbox.get()
            try:
                if item is None:
                    await conn.ws.close(code=4000)
                    return
                if isinstance(item, bytes):
                    await conn.ws.send_bytes(item)
                else:
                    await conn.ws.send_text(item)
            finally:
                conn.outbox.task_done()

    def attach(self, ws: Any) -> Connection:
        """A new connection becomes the participant's; an older one is told and closed."""
        with self._lock:
            self._connections += 1
            conn = Connection(ws, asyncio.Queue(), self._connections)
            old, self._conn = self._conn, conn
            self.generation += 1
            self.keys = (0, frozenset())  # a new page numbers its key events from 1
            if self._page is not None:
                conn.outbox.put_nowait(json.dumps(self._page))
        if old is not None:
            old.closed = True
            old.outbox.put_nowait(json.dumps({"type": "replaced"}))
            old.outbox.put_nowait(None)
        self.notify(f"participant's browser connected (connection {conn.number})")
        return conn

    def detach(self, conn: Connection) -> None:
        with self._lock:
            conn.closed = True
            if self._conn is not conn:
                return
            self._conn = None
            self.generation += 1
            self.keys = (0, frozenset())
        self.notify(f"participant's browser disconnected (connection {conn.number})")

    def receive(self, conn: Connection, text: str) -> None:
        """One text message from a browser: checked, then acted on or ignored."""
        try:
            msg = parse_client_message(text)
        except ClientMessageError as exc:
            self.ignore(conn, str(exc))
            return
        with self._lock:
            if conn is not self._conn:
                return
            kind = msg["type"]
            if kind == "keys":
                if msg["id"] > self.keys[0]:
                    self.keys = (msg["id"], msg["keys"])
            elif kind in REPORTS:
                self._keep_report(kind, msg["run"], msg["samples"])
            elif self._page is None or msg["seq"] != self._seq:
                pass  # an answer to a page that is gone (a double click, a slow network)
            elif self._page["page"] == "episode":
                if msg["type"] == "action" and msg["action"] == "done":
                    self.end_request = msg["seq"]
            else:
                with contextlib.suppress(queue.Full):  # a flood of answers: the first ones are enough
                    self._inbox.put_nowait(msg)

    def _keep_report(self, kind: str, run: str, samples: list[float]) -> None:
        """Keep the samples of the episode that runs now (its page's run id), at most `MAX_REPORTED` per kind;
        reports of other runs are dropped, so a page cannot grow the server's memory."""
        if self._page is None or self._page.get("page") != "episode" or self._page.get("run") != run:
            return
        if any(r != run for _, r in self._reports):
            self._reports = {key: v for key, v in self._reports.items() if key[1] == run}
        kept = self._reports.setdefault((kind, run), [])
        kept.extend(samples[:MAX_REPORTED - len(kept)])

    def ignore(self, conn: Connection, reason: str) -> None:
        """Log a message that was not acted on (the first few per connection, then every 100th)."""
        conn.ignored += 1
        if conn.ignored <= LOGGED_PER_CONNECTION or conn.ignored % 100 == 0:
            log.warning("ignored a message from connection %d (%d so far): %s", conn.number, conn.ignored, reason)
