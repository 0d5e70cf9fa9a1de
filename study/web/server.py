"""``study run --participant N`` for a person: the web server and the session, side by side.

The session loop runs in the main thread, exactly as for a simulated participant, so Ctrl-C (or
SIGTERM) interrupts it the same way and the next ``study run`` resumes. uvicorn serves the page in a
daemon thread on a socket bound here first (so a busy port is a clear error, and port 0 a free one).
The terminal tells the experimenter where the participant is.
"""

from __future__ import annotations

import logging
import secrets
import signal
import socket
import sys
import threading
import time
import webbrowser
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
import uvicorn

from study import design
from study.errors import UsageError
from study.protocol import Protocol
from study.session import Progress, RunResult, StudyInterrupted, choose_set, run_participant
from study.store import Store
from study.web.app import make_app, needs_token
from study.web.hub import Hub
from study.web.participant import WebParticipant

MAX_WS_MESSAGE = 65_536  # bytes; uvicorn closes a websocket that sends more at once


class WebServer:
    """uvicorn serving ``app`` on ``host:port`` in a daemon thread."""

    def __init__(self, app: Any, host: str, port: int) -> None:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.sock = socket.socket(family, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.sock.bind((host, port))
        except OSError as exc:
            self.sock.close()
            raise UsageError(f"cannot serve the participant's page on {host}:{port}: {exc.strerror}") from None
        self.port = self.sock.getsockname()[1]
        config = uvicorn.Config(app, log_level="warning", access_log=False, lifespan="off",
                                ws_max_size=MAX_WS_MESSAGE, timeout_graceful_shutdown=2)
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True,
                                       name="study-web")

    def start(self, timeout: float = 20.0) -> None:
        self.thread.start()
        deadline = time.monotonic() + timeout
        while not self.server.started:
            if not self.thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError("the participant's web server did not start")
            time.sleep(0.01)

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=5)
        self.sock.close()


def participant_url(host: str, port: int, token: str | None) -> str:
    shown = socket.gethostname() if host in ("0.0.0.0", "::") else host
    shown = f"[{shown}]" if ":" in shown else shown
    return f"http://{shown}:{port}/" + (f"?token={token}" if token else "")


def _sigterm(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def run_in_browser(protocol: Protocol, data_dir: Path, participant: int, *, task: str | None = None,
                   host: str = "127.0.0.1", port: int = 0, open_browser: bool = True, max_episodes: int | None = None,
                   redo: bool = False, allow_protocol_change: bool = False, say: Callable[[str], None] = print,
                   progress: Progress | None = None) -> RunResult:
    """Serve the participant's page and run (or resume) one set of the participant until they finish:
    ``task``, or the participant's next unfinished set.

    ``say`` gets every line for the experimenter (the URL, connections); ``progress`` the session's
    events, as for a simulated participant.
    """
    store = Store(data_dir)
    try:
        task = choose_set(protocol, store, participant, task, redo)
    except BaseException:
        store.close()
        raise
    torch.set_num_threads(1)
    # The server thread must get the GIL soon after a frame is queued, even while the session thread
    # learns (the default switch interval, 5 ms, can delay a frame by several of them).
    sys.setswitchinterval(0.001)
    if not logging.getLogger("study.web").handlers:
        handler = logging.StreamHandler()
        handler.setFormatter(logging.Formatter("  [web] %(message)s"))
        logging.getLogger("study.web").addHandler(handler)
    token = secrets.token_urlsafe(24) if needs_token(host) else None

    def notify(text: str) -> None:
        say(f"  {text}")

    try:  # refused before anything is served: a second session of this set, a bad data directory
        lock = store.lock_participant(participant, task)
    except BaseException:
        store.close()
        raise
    hub = Hub(notify=notify)
    try:
        server = WebServer(make_app(hub, token, title=protocol.name), host, port)
        server.start()
    except BaseException:
        lock.release()
        store.close()
        raise
    url = participant_url(host, server.port, token)
    say(f"participant {participant} ({task}): the study page is {url}")
    if token:
        say("  (not on loopback: the page needs the token in this URL; other requests get 403)")
    say("  Ctrl-C stops safely; the same command resumes (keep --port to let the same tab reconnect)")
    if open_browser and not webbrowser.open(url):
        say("  (no browser found here: open the URL by hand)")

    rounds = max_episodes or protocol.episodes.max_per_condition
    person = WebParticipant(hub, protocol.make_task(participant, task), protocol.texts.welcome,
                            protocol.texts.thanks, design.assign(protocol, participant, task).seed, notify,
                            max_rounds=rounds)
    previous = signal.signal(signal.SIGTERM, _sigterm)
    try:
        return run_participant(protocol, participant, person, store, simulated=False, task=task,
                               max_episodes=max_episodes, redo=redo, allow_protocol_change=allow_protocol_change,
                               progress=progress, lock=lock)
    except BaseException as exc:
        text = ("The experimenter has paused the study. Please tell the experimenter; you will continue "
                "where you left off." if isinstance(exc, (KeyboardInterrupt, StudyInterrupted)) else
                "Something went wrong on the experimenter's computer. Please tell the experimenter.")
        hub.show({"page": "stopped", "text": text})
        hub.flush()
        raise
    finally:
        signal.signal(signal.SIGTERM, previous)
        hub.stopped.set()
        server.stop()
        store.close()
