"""``study run --participant N`` for a person: the web server and the session, side by side.

The session loop runs in the main thread, exactly as for a simulated participant, so Ctrl-C (or
SIGTERM) interrupts it the same way and the next ``study run`` resumes. uvicorn serves the page in a
daemon thread on a socket bound here first (so a busy port is a clear error, and port 0 a free one).
The terminal tells the experimenter where the participant is.
"""

from __future__ import annotations

import argparse
import logging
import signal
import socket
import sys
import threading
import time
import webbrowser
from pathlib import Path
from typing import Any

import uvicorn
from rich.console import Console
from rich.markup import escape

from study import design
from study.session import StudyInterrupted, run_participant
from study.store import Store
from study.web.app import make_app, needs_token
from study.web.hub import Hub
from study.web.participant import WebParticipant

console = Console(stderr=True, highlight=False)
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
            from study.cli import UsageError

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


def run_in_browser(args: argparse.Namespace, protocol: Any, data_dir: Path) -> int:
    """Serve the participant's page and run (or resume) the participant; 0 when they finished."""
    import secrets

    import torch

    torch.set_num_threads(1)
    # The server thread must get the GIL soon after a frame is queued, even while the session thread
    # learns (the default switch interval, 5 ms, can delay a frame by several of them).
    sys.setswitchinterval(0.001)
    pid = args.participant
    if not logging.getLogger("study.web").handlers:
        handler = logging.StreamHandler()
        handler.setFormatter(logging.Formatter("  [web] %(message)s"))
        logging.getLogger("study.web").addHandler(handler)
    token = secrets.token_urlsafe(24) if needs_token(args.host) else None

    def notify(text: str) -> None:
        console.print(f"  [dim]{escape(text)}[/]")

    hub = Hub(notify=notify)
    server = WebServer(make_app(hub, token, title=protocol.name), args.host, args.port)
    server.start()
    url = participant_url(args.host, server.port, token)
    print(f"participant {pid}: the study page is {url}", flush=True)
    if token:
        print("  (not on loopback: the page needs the token in this URL; other requests get 403)", flush=True)
    print("  Ctrl-C stops safely; the same command resumes (keep --port to let the same tab reconnect)", flush=True)
    if not args.no_browser and not webbrowser.open(url):
        print("  (no browser found here: open the URL by hand)", flush=True)

    def progress(kind: str, **info: Any) -> None:
        if kind == "condition":
            where = "practice" if info["position"] < 0 else f"part {info['position'] + 1}"
            console.print(f"participant {info['participant']}: [bold]{escape(info['label'])}[/] "
                          f"({info['condition']}, {where})")
        elif kind == "episode":
            ev = info["evaluation"]
            console.print(f"  round {info['episode'] + 1}: return {info['episode_return']:.1f}"
                          + (f", policy {ev:.1f}" if ev is not None else ""))
        elif kind == "restart":
            console.print(f"  round {info['episode'] + 1} interrupted ({escape(info['reason'])}); it will be re-run")

    store = Store(data_dir)
    participant = WebParticipant(hub, protocol.make_task(pid), protocol.texts.welcome, protocol.texts.thanks,
                                 design.assign(protocol, pid).seed, notify)
    previous = signal.signal(signal.SIGTERM, _sigterm)
    try:
        result = run_participant(protocol, pid, participant, store, simulated=False,
                                 max_episodes=args.max_episodes, redo=args.redo,
                                 allow_protocol_change=args.allow_protocol_change, progress=progress)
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
    print(f"participant {result.participant} (attempt {result.attempt}) completed: "
          f"{' -> '.join(result.conditions)}; data in {data_dir}", flush=True)
    return 0
