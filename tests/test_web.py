"""The participant's browser interface: the real CLI server, headless Chromium, the real SQLite store.

Each task's test walks a participant through every page (welcome, instructions, practice, a TIPS
condition with held keys, the early stop, the NASA-TLX, a second condition, thanks) and saves a
screenshot of each page under reports/ui/<task>/. CartPole also reloads the page mid-episode;
LunarLander also sends a crafted NASA-TLX submission that the server refuses. Then: a server killed
mid-episode and started again (the open tab reconnects, and resends NASA-TLX answers lost with a
connection), the last page written before the server stops, the session token off loopback with junk
messages, and the session's restart hook against an uninterrupted run.
"""

from __future__ import annotations

import asyncio
import functools
import json
import os
import re
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import yaml
from helpers import demo_data
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from study import design
from study.participants import SimulatedParticipant, StepView
from study.protocol import load_protocol
from study.session import EpisodeRestart, run_participant
from study.store import Store
from study.web.frames import pack
from study.web.hub import MAX_INBOX, MAX_REPORTED, ClientMessageError, Hub, parse_client_message
from study.web.keys import key_layout
from study.web.testing import CHROMIUM, BrowserParticipant, StudyServer, launch_chromium
from tips.feedback import Feedback
from tips.tasks import TASKS
from tips.teachers.tlx import TlxModelParams

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "protocols" / "demo.yaml"
SHOTS = ROOT / "reports" / "ui"
SUBSCALES = ("mental", "physical", "temporal", "performance", "effort", "frustration")
OVERRIDES = {"cartpole": {"max_steps": 40},
             "reacher": {"max_steps": 80, "n_explore": 300, "fdm_epochs": 5},
             "lunarlander": {"max_steps": 40, "n_explore": 500, "fdm_epochs": 2}}
STEP_MS = {"cartpole": 75, "reacher": 50, "lunarlander": 80}

needs_chromium = pytest.mark.skipif(not Path(CHROMIUM).exists(), reason=f"no Chromium at {CHROMIUM}")


def tiny_protocol(tmp_path: Path, task: str, conditions: tuple[str, ...] = ("tips", "teleop_action"),
                  episodes: int = 2, practice: int = 1, pairwise: bool = False, **overrides: Any) -> Path:
    """demo.yaml cut down: one task (2 participants), a few conditions, short episodes."""
    data = demo_data()
    data["name"] = f"web-{task}"
    data["conditions"] = [c for c in data["conditions"] if c["id"] in conditions]
    data["tasks"] = [{"task": task, "participants": 2, "overrides": {**OVERRIDES[task], **overrides}}]
    data["episodes"] = {"max_per_condition": episodes, "evaluation_rollouts": 1, "practice": practice}
    data["questionnaire"] = {"tlx": {"scale": "raw10", "pairwise": pairwise}}
    path = tmp_path / f"{task}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def read_db(data_dir: Path) -> sqlite3.Connection:
    db = sqlite3.connect(f"file:{data_dir / 'study.db'}?mode=ro", uri=True)
    db.row_factory = sqlite3.Row
    return db


def feedback_rows(db: sqlite3.Connection, episode_id: int) -> list[list[int] | None]:
    rows = db.execute("SELECT feedback FROM steps WHERE episode_id = ? ORDER BY t", (episode_id,)).fetchall()
    return [None if r[0] is None else np.frombuffer(r[0], np.int8).tolist() for r in rows]


@pytest.fixture(scope="module")
def chromium():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = launch_chromium(pw)
        yield browser
        browser.close()


# ---------------------------------------------------------------------------------- a whole participant

# keys held in the TIPS condition, and the feedback each set gives (state space)
TIPS_KEYS = {"cartpole": [(["ArrowLeft"], [-1])],
             "reacher": [(["ArrowUp"], [0, 1]), (["z"], [0, 0])],  # Z: hold the fingertip still
             "lunarlander": [(["ArrowUp", "ArrowLeft"], [1, 1])]}  # two keys combine: up and anticlockwise
TLX_TIPS = {"mental": 7, "physical": 2, "temporal": 5, "performance": 9, "effort": 0, "frustration": 10}
TLX_OTHER = {"mental": 3, "physical": 8, "temporal": 1, "performance": 0, "effort": 6, "frustration": 4}


def drop_mental_once(route: Any) -> None:
    """Forward the page's websocket, removing the Mental Demand rating from the first NASA-TLX submission."""
    server = route.connect_to_server()
    crafted = {"done": False}

    def from_page(message: str | bytes) -> None:
        msg = json.loads(message) if isinstance(message, str) else None
        if not crafted["done"] and isinstance(msg, dict) and msg.get("type") == "tlx":
            msg["answers"]["ratings"].pop("mental")
            message = json.dumps(msg)
            crafted["done"] = True
        server.send(message)

    route.on_message(from_page)
    server.on_message(lambda message: route.send(message))


def lose_first_tlx(lost: list[dict[str, Any]], route: Any) -> None:
    """Forward the page's websocket, except the first NASA-TLX submission: it is lost with the connection
    (and kept in ``lost``)."""
    server = route.connect_to_server()

    def from_page(message: str | bytes) -> None:
        msg = json.loads(message) if isinstance(message, str) else None
        if isinstance(msg, dict) and msg.get("type") == "tlx" and not lost:
            lost.append(msg)
            route.close()
            server.close()
            return
        server.send(message)

    route.on_message(from_page)
    server.on_message(lambda message: route.send(message))


def run_tips_condition(b: BrowserParticipant, task: str) -> None:
    """Round 1 with held keys (CartPole: reloaded first, then re-run); round 2 ended early, mid-episode."""
    b.wait_for("start", ready="true")
    b.shot("instructions-tips")
    b.click("#start-button")
    b.wait_for("episode")
    if task == "cartpole":
        b.page.wait_for_timeout(300)
        assert b.state()["page"] == "episode", "the episode ended before the reload"
        b.page.reload()
        b.wait_for("start", ready="true")
        assert "starts again from the beginning" in b.page.inner_text("#restart-note")
        b.shot("restart-after-reload")
        b.click("#start-button")
        b.wait_for("episode")
    b.page.wait_for_timeout(400)  # a few steps without feedback first
    for keys, _ in TIPS_KEYS[task]:
        for key in keys:
            b.page.keyboard.down(key)
        b.page.wait_for_function("n => document.querySelectorAll('#episode-keys g.held').length === n",
                                 arg=len(keys), timeout=5000)
        if keys == TIPS_KEYS[task][0][0]:
            b.shot("episode-tips-feedback")
        b.hold([], 0.6)
        for key in reversed(keys):
            b.page.keyboard.up(key)
    b.finish_episode()
    b.shot("summary-tips")
    b.click("#next")
    b.wait_for("episode", round="2")
    b.page.wait_for_timeout(300)
    b.click("#done")
    b.page.wait_for_selector("#confirm[open]")
    b.shot("confirm-done")
    b.click("#confirm-yes")


def answer_tlx(b: BrowserParticipant, ratings: dict[str, int], name: str, craft: bool = False,
               lose: bool = False) -> None:
    """Fill and submit the NASA-TLX. ``craft``: a submission without one rating is refused first.
    ``lose``: the first submission is lost with the connection, which the page must notice and resend."""
    b.wait_for("tlx")
    lost: list[dict[str, Any]] = []
    if lose:
        b.page.route_web_socket("**/ws", functools.partial(lose_first_tlx, lost))
        b.page.reload()
        b.wait_for("tlx")
    if craft:  # the crafted submission goes through the page's own (re-opened) websocket
        b.page.route_web_socket("**/ws", drop_mental_once)
        b.page.reload()
        b.wait_for("tlx")
        b.fill_tlx(ratings)
        b.submit_tlx()
        b.page.wait_for_selector("#tlx-errors:not([hidden])")
        assert "Mental Demand" in b.page.inner_text("#tlx-errors")
        assert b.page.is_visible('#tlx fieldset.error[data-item="mental"]')
        b.shot("tlx-refused")
        assert b.state()["page"] == "tlx"
    b.fill_tlx(ratings)
    b.shot(name)
    b.submit_tlx()
    b.wait_any(("start", "thanks"))
    if lose:
        assert [m["answers"]["ratings"] for m in lost] == [ratings]


@needs_chromium
@pytest.mark.parametrize("task", ["cartpole", "reacher", "lunarlander"])
def test_a_participant_goes_through_every_page_into_the_store(task: str, tmp_path: Path, chromium: Any) -> None:
    protocol = tiny_protocol(tmp_path, task)
    data = tmp_path / "data"
    shots = SHOTS / task
    shutil.rmtree(shots, ignore_errors=True)
    context = chromium.new_context(viewport={"width": 1280, "height": 860})
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    b = BrowserParticipant(page, shots)
    with StudyServer(protocol, data, 2) as server:
        page.goto(server.wait_url())
        b.wait_for("welcome")
        b.shot("welcome")
        b.click("#continue")
        b.wait_for("start", ready="true", condition="__practice__")
        b.shot("instructions-practice")
        page.keyboard.press(" ")  # Space starts a round
        b.wait_for("episode")
        page.keyboard.down("ArrowRight")
        page.wait_for_selector("#feedback-text.on", timeout=5000)
        b.shot("episode-practice")
        b.hold([], 0.5)
        page.keyboard.up("ArrowRight")
        b.finish_episode()
        b.shot("summary-practice")
        page.keyboard.press(" ")
        for _ in range(2):  # the two conditions, in the participant's order
            state = b.wait_for("start")
            if state["condition"] == "tips":
                run_tips_condition(b, task)
                answer_tlx(b, TLX_TIPS, "tlx-tips", craft=task == "lunarlander")
            else:
                b.wait_for("start", ready="true")
                b.shot("instructions-teleop")
                b.click("#start-button")
                b.wait_for("episode")
                b.hold(["ArrowLeft"], 0.4)
                b.finish_episode()
                b.done()  # after the episode: ends the condition before its last round
                answer_tlx(b, TLX_OTHER, "tlx-teleop")
        b.wait_for("thanks")
        b.shot("thanks")
        assert server.wait(60) == 0, server.output
    context.close()
    assert not errors, errors

    db = read_db(data)
    assert db.execute("SELECT status FROM attempts").fetchone()[0] == "completed"
    answers = {r["condition"]: json.loads(r["answers"]) for r in db.execute("SELECT * FROM questionnaires")}
    assert answers == {"tips": {"ratings": TLX_TIPS, "weights_choices": None},
                       "teleop_action": {"ratings": TLX_OTHER, "weights_choices": None}}
    stops = dict(db.execute("SELECT condition, stop_reason FROM conditions").fetchall())
    assert stops == {"__practice__": "max_episodes", "tips": "participant", "teleop_action": "participant"}
    episodes = db.execute("SELECT * FROM episodes ORDER BY id").fetchall()
    by = {(e["condition"], e["episode"], e["status"]): e for e in episodes}
    # TIPS round 1 completed with the held keys' feedback; round 2 ended by "I'm done teaching"
    first = by[("tips", 0, "completed")]
    fb = feedback_rows(db, first["id"])
    assert fb[0] is None and None in fb
    for _, signs in TIPS_KEYS[task]:
        assert signs in fb, f"no step with feedback {signs}: {fb}"
    assert first["feedback_steps"] == sum(f is not None for f in fb)
    ended = by[("tips", 1, "interrupted")]
    assert json.loads(ended["timing"]) == {"interrupted": "participant ended the condition during the episode"}
    assert ("tips", 1, "completed") not in by
    teleop = [e for e in episodes if e["condition"] == "teleop_action"]
    assert [(e["episode"], e["status"], e["participant_stopped"]) for e in teleop] == [(0, "completed", 1)]
    if task == "cartpole":  # the reloaded round: kept, marked, and run again from its start with the same seed
        reloaded = by[("tips", 0, "interrupted")]
        assert json.loads(reloaded["timing"])["interrupted"].startswith("restarted:")
        assert reloaded["seed"] == first["seed"] and reloaded["id"] < first["id"]
    # the real-time record of every completed episode
    for e in episodes:
        if e["status"] == "completed":
            timing = json.loads(e["timing"])
            assert abs(timing["step_period_ms"] - STEP_MS[task]) < 0.05 * STEP_MS[task], timing
    timing = json.loads(first["timing"])
    assert 0 < timing["latency_ms"] < 1000 and timing["latency_p99_ms"] >= timing["latency_ms"] - 1e-9
    assert len(sorted(shots.glob("*.png"))) >= 12


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@needs_chromium
def test_a_killed_server_resumes_and_the_open_page_reconnects(tmp_path: Path, chromium: Any) -> None:
    protocol = tiny_protocol(tmp_path, "cartpole", conditions=("teleop_action",), practice=0, max_steps=80)
    data, port = tmp_path / "data", free_port()
    page = chromium.new_page(viewport={"width": 1280, "height": 860})
    b = BrowserParticipant(page, SHOTS / "resume")
    with StudyServer(protocol, data, 1, port=port) as server:
        page.goto(server.wait_url())
        b.wait_for("welcome")
        b.click("#continue")
        b.wait_for("start", ready="true")
        b.click("#start-button")
        b.wait_for("episode")
        page.wait_for_timeout(1300)  # the store writes steps at least every second
        assert b.state()["page"] == "episode", "the episode ended before the kill"
        server.proc.send_signal(signal.SIGKILL)
        server.proc.wait(10)
    page.wait_for_selector("#offline:not([hidden])")
    b.shot("connection-lost")
    with StudyServer(protocol, data, 1, port=port) as server:  # the same command, the same tab
        base = server.wait_url().rstrip("/")
        assert httpx.get(base + "/static/app.js").status_code == 200
        assert httpx.get(base + "/", headers={"host": f"rebound.example:{port}"}).status_code == 403
        b.wait_for("welcome", timeout=30)
        assert page.is_hidden("#offline")
        b.click("#continue")
        b.wait_for("start", ready="true", round="1")
        b.click("#start-button")
        for _ in range(2):
            b.wait_for("episode")
            b.hold(["ArrowRight"], 0.3)
            b.finish_episode()
            page.keyboard.press(" ")
        answer_tlx(b, TLX_OTHER, "tlx", lose=True)
        b.wait_for("thanks")
        assert server.wait(60) == 0, server.output
    page.close()
    db = read_db(data)
    rows = db.execute("SELECT episode, status FROM episodes ORDER BY id").fetchall()
    assert [tuple(r) for r in rows] == [(0, "interrupted"), (0, "completed"), (1, "completed")]
    killed = db.execute("SELECT COUNT(*) FROM steps WHERE episode_id = 1").fetchone()[0]
    assert killed > 0  # the steps flushed before the kill are kept with the interrupted episode
    # the killed session is marked interrupted when the participant is run again
    assert [r[0] for r in db.execute("SELECT status FROM sessions ORDER BY id")] == ["interrupted", "completed"]
    stored = [json.loads(r[0]) for r in db.execute("SELECT answers FROM questionnaires")]
    assert stored == [{"ratings": TLX_OTHER, "weights_choices": None}]  # the resent answers, stored once


# ---------------------------------------------------------------------------------- the token, and junk

@needs_chromium
def test_a_non_loopback_host_needs_the_token_and_junk_messages_are_ignored(tmp_path: Path) -> None:
    protocol = tiny_protocol(tmp_path, "cartpole", conditions=("teleop_action",))
    data = tmp_path / "data"
    with StudyServer(protocol, data, 1, host="0.0.0.0") as server:
        url = server.wait_url()
        token = url.split("?token=", 1)[1]
        assert len(token) >= 24
        port = int(url.split(":")[2].split("/")[0])
        base = f"http://127.0.0.1:{port}"
        for path in ("/", "/static/app.js", "/?token=wrong", "/nothing"):
            assert httpx.get(base + path).status_code == 403, path
        ws_url = f"ws://127.0.0.1:{port}/ws"
        for attempt in (ws_url, ws_url + "?token=wrong"):
            with pytest.raises(InvalidStatus) as refused:
                connect(attempt, open_timeout=10)
            assert refused.value.response.status_code == 403
        with pytest.raises(InvalidStatus):  # the right token from another site's page
            connect(f"{ws_url}?token={token}", origin="http://elsewhere.example", open_timeout=10)
        page = httpx.get(f"{base}/?token={token}")
        assert page.status_code == 200 and "study_token=" in page.headers["set-cookie"]
        assert "default-src 'self'" in page.headers["content-security-policy"]
        assert httpx.get(base + "/static/app.js", cookies={"study_token": token}).status_code == 200
        with connect(f"{ws_url}?token={token}", open_timeout=10, max_size=2**20) as ws:
            welcome = json.loads(ws.recv(timeout=20))
            assert welcome["page"] == "welcome"
            for junk in ("not json", "[1, 2]", '{"type": "keys", "id": "x", "keys": []}',
                         '{"type": "action", "seq": 1, "action": "<script>"}', '{"type": "latency", "run": 1}',
                         json.dumps({"type": "keys", "id": 1, "keys": ["a" * 500]}), '{"type": "launch"}',
                         json.dumps({"type": "tlx", "seq": welcome["seq"], "answers": "x" * 40_000}),
                         json.dumps({"type": "action", "seq": welcome["seq"] + 5, "action": "continue"})):
                ws.send(junk)
            ws.send(b"\x00binary")
            ws.send(json.dumps({"type": "action", "seq": welcome["seq"], "action": "continue"}))
            start = json.loads(ws.recv(timeout=20))
            assert start["page"] == "start" and start["condition"]["id"] == "__practice__"
        assert server.proc.poll() is None, server.output
        assert "ignored a message" in server.output
        server.stop()
        assert server.proc.returncode == 130, server.output
    db = read_db(data)
    assert db.execute("SELECT status FROM sessions").fetchone()[0] == "interrupted"


def test_client_messages_are_checked() -> None:
    assert parse_client_message('{"type": "keys", "id": 3, "keys": ["ArrowLeft"]}') == \
        {"type": "keys", "id": 3, "keys": frozenset({"ArrowLeft"})}
    assert parse_client_message('{"type": "action", "seq": 2, "action": "done"}')["action"] == "done"
    for bad in ("", "{", "null", '{"type": "keys", "id": true, "keys": []}', '{"type": "keys", "id": 1}',
                '{"type": "action", "seq": 1.5, "action": "next"}', '{"type": "action", "seq": 1, "action": "x"}',
                '{"type": "latency", "run": "r", "samples": [1e9]}', '{"type": "latency", "samples": [1]}',
                '{"type": "latency", "run": "r", "samples": ["1"]}',
                '{"type": "latency", "run": "r", "samples": [NaN]}',
                "x" * 40_000):
        with pytest.raises(ClientMessageError):
            parse_client_message(bad)


def test_frames_and_the_key_picture() -> None:
    message = pack({"t": 3, "ack": 7, "keys": ["ArrowLeft"]}, b"\xff\xd8jpeg")
    n = int.from_bytes(message[:4], "big")  # as the page reads it: 4-byte length, JSON header, picture
    header, picture = json.loads(message[4:4 + n]), message[4 + n:]
    assert header == {"t": 3, "ack": 7, "keys": ["ArrowLeft"]} and picture == b"\xff\xd8jpeg"
    layout = {k["key"]: k for k in key_layout({"ArrowLeft": (0, -1), "ArrowRight": (0, 1)}, "z")}
    assert set(layout) == {"z", "ArrowUp", "ArrowDown", "ArrowLeft", "ArrowRight"}
    assert layout["z"]["used"] and layout["ArrowLeft"]["used"] and not layout["ArrowUp"]["used"]
    assert layout["z"]["x"] < layout["ArrowLeft"]["x"] and layout["z"]["label"] == "Z"


# ---------------------------------------------------------------------------------- the session's restart hook

class LosesConnection(SimulatedParticipant):
    """A simulated participant whose "browser" drops once at each of the given (condition, episode, step)."""

    drops: set[tuple[str, int, int]]

    def feedback(self, view: StepView) -> Feedback:
        where = (self.condition, view.episode, view.t)
        if where in self.drops:
            self.drops.discard(where)
            raise EpisodeRestart("connection lost")
        return super().feedback(view)


def comparable_data(data_dir: Path) -> dict[str, list[tuple]]:
    db = read_db(data_dir)
    done = "FROM episodes e WHERE e.status = 'completed'"
    return {
        "episodes": db.execute(f"SELECT condition, episode, seed, return, length, feedback_steps, participant_stopped "
                               f"{done} ORDER BY condition, episode").fetchall(),
        "steps": db.execute("SELECT e.condition, e.episode, s.t, s.obs, s.action, s.feedback, s.reward FROM steps s "
                            "JOIN episodes e ON e.id = s.episode_id WHERE e.status = 'completed' "
                            "ORDER BY e.condition, e.episode, s.t").fetchall(),
        "evaluations": db.execute("SELECT e.condition, e.episode, v.mean_return FROM evaluations v JOIN episodes e "
                                  "ON e.id = v.episode_id ORDER BY e.condition, e.episode").fetchall(),
        "tlx": db.execute("SELECT condition, answers FROM questionnaires ORDER BY condition").fetchall(),
    }


def test_a_restarted_episode_gives_the_data_of_an_uninterrupted_run(tmp_path: Path) -> None:
    protocol = load_protocol(tiny_protocol(tmp_path, "cartpole", episodes=3))
    seed = design.assign(protocol, 2).seed

    def participant(drops: set[tuple[str, int, int]]) -> LosesConnection:
        p = LosesConnection(seed=seed, teacher_params=protocol.teacher_params(2, seed),
                            tlx_params=TlxModelParams.from_dict(protocol.simulated.tlx))
        p.drops = drops
        return p

    drops = {("tips", 0, 12), ("tips", 2, 5), ("teleop_action", 1, 8)}
    for name, lost in (("clean", set()), ("restarted", set(drops))):
        store = Store(tmp_path / name)
        try:
            run_participant(protocol, 2, participant(lost), store, simulated=True)
        finally:
            store.close()
    clean, restarted = comparable_data(tmp_path / "clean"), comparable_data(tmp_path / "restarted")
    for table in clean:
        assert [tuple(r) for r in clean[table]] == [tuple(r) for r in restarted[table]], table
    marked = read_db(tmp_path / "restarted").execute(
        "SELECT condition, episode, timing FROM episodes WHERE status = 'interrupted' ORDER BY id").fetchall()
    assert [(r[0], r[1]) for r in marked] == [("tips", 0), ("tips", 2), ("teleop_action", 1)]
    assert all(json.loads(r[2])["interrupted"] == "restarted: connection lost" for r in marked)


# ---------------------------------------------------------------------------------- the page without traps

def focused_id(page: Any) -> str:
    return page.evaluate("() => document.activeElement ? document.activeElement.id : ''")


def check_confirm_dialog(b: BrowserParticipant) -> None:
    """On a summary: Space on the focused done button opens the dialog (it does not start the next round);
    Escape closes it and focus returns; Tab stays inside; "No" goes back."""
    page = b.page
    seq = b.state()["seq"]
    page.focus("#summary-done")
    page.keyboard.press(" ")
    page.wait_for_selector("#confirm[open]")
    assert b.state()["page"] == "summary" and b.state()["seq"] == seq, "Space on the done button ran Next round"
    assert focused_id(page) == "confirm-no"
    for _ in range(5):
        page.keyboard.press("Tab")
        assert page.evaluate("() => document.getElementById('confirm').contains(document.activeElement)")
    page.keyboard.press("Escape")
    page.wait_for_selector("#confirm:not([open])", state="attached")
    assert focused_id(page) == "summary-done" and b.state()["seq"] == seq
    b.click("#summary-done")
    page.wait_for_selector("#confirm[open]")
    b.click("#confirm-no")
    assert focused_id(page) == "summary-done" and b.state()["page"] == "summary"


@needs_chromium
def test_the_page_has_no_traps(tmp_path: Path, chromium: Any) -> None:
    protocol = tiny_protocol(tmp_path, "cartpole", episodes=5, max_steps=60)
    data = tmp_path / "data"
    page = chromium.new_page(viewport={"width": 1280, "height": 860})
    errors: list[str] = []
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    b = BrowserParticipant(page, SHOTS / "traps")
    with StudyServer(protocol, data, 1, "--max-episodes", "2") as server:
        url = server.wait_url()
        with StudyServer(protocol, data, 1, "--max-episodes", "2") as second:  # the same participant again
            assert second.wait(60) == 2
            assert "being run by another process" in second.output and "study page is" not in second.output
        page.goto(url)
        b.wait_for("welcome")
        assert "at most 2 rounds" in page.inner_text("#welcome-text")  # --max-episodes, not the protocol's 5
        b.click("#continue")
        b.wait_for("start", ready="true", condition="__practice__")
        assert "Keep the pole upright" in page.inner_text("#start-goal")
        page.keyboard.press(" ")
        b.wait_for("episode")
        assert "Keep the pole upright" in page.inner_text("#episode-goal")
        page.set_viewport_size({"width": 390, "height": 844})  # a phone
        page.wait_for_timeout(200)
        width = page.evaluate("() => document.getElementById('view').getBoundingClientRect().width")
        page_width = page.evaluate("() => document.documentElement.scrollWidth")
        b.shot("episode-phone")
        assert width >= 300 and page_width <= 390, (width, page_width)
        page.set_viewport_size({"width": 1280, "height": 860})
        b.finish_episode()
        assert re.fullmatch(r"The pole fell after \d+\.\d s\.|Time up \(4\.5 s\)\.", page.inner_text("#summary-cause"))
        page.keyboard.press(" ")
        for _ in range(2):
            state = b.wait_for("start", ready="true")
            learns = state["condition"] == "tips"
            label = "I\u2019m done teaching" if learns else "I\u2019m done with this part"
            assert label in page.inner_text("#start-rounds")
            b.click("#start-button")
            b.wait_for("episode", round="1")
            assert page.is_hidden("#done-box"), "the condition could be ended before one round was completed"
            b.finish_episode()
            assert page.inner_text("#summary-done") == label
            if learns:
                check_confirm_dialog(b)
                b.click("#next")
                b.wait_for("episode", round="2")
                assert page.is_visible("#done")
                b.done()  # ends the condition in round 2
            else:
                b.done()  # after round 1
            b.wait_for("tlx")
            b.fill_tlx(TLX_TIPS)
            b.submit_tlx()
            locked = page.evaluate("() => [...document.querySelectorAll('#tlx input')].every((i) => i.disabled)")
            assert locked, "the NASA-TLX stayed editable after Submit"
            page.wait_for_selector("#tlx-status:has-text('Saved'), body:not([data-page='tlx'])", state="attached")
        b.wait_for("thanks")
        assert server.wait(60) == 0, server.output
    page.close()
    assert not errors, errors
    assert "participant ended tips in round 2" in server.output
    assert "participant ended teleop_action in round 1" in server.output
    db = read_db(data)
    counts = dict(db.execute("SELECT condition, COUNT(*) FROM episodes WHERE status = 'completed' "
                             "GROUP BY condition").fetchall())
    assert counts["tips"] == 1 and counts["teleop_action"] == 1  # every ended condition has a completed round
    status = subprocess.run([sys.executable, "-m", "study_cli", "status", "--protocol", str(protocol), "--data-dir",
                             str(data)], cwd=ROOT, capture_output=True, text=True, env=dict(os.environ, COLUMNS="250"))
    row = next(line for line in status.stdout.splitlines() if line.strip().startswith("│ 1"))
    assert row.count("1/2 ended early") == 2, status.stdout  # of 2 rounds (--max-episodes), not 5


def test_every_bound_key_is_explained() -> None:
    words = {"ArrowLeft": "Left", "ArrowRight": "Right", "ArrowUp": "Up", "ArrowDown": "Down"}
    for task in TASKS.values():
        for keys, help_lines in ((task.state_keys, task.key_help_state), (task.action_keys, task.key_help_action)):
            text = " ".join(help_lines)
            for key in keys:
                assert words.get(key, key).lower() in text.lower(), (task.name, key, help_lines)
        if task.hold_key:
            assert f"{task.hold_key.upper()}:" in " ".join(task.key_help_state)
        assert task.goal, task.name


def test_reports_and_answers_cannot_grow_the_server() -> None:
    hub = Hub()
    conn = hub.attach(object())
    hub.show({"page": "episode", "run": "r1"})
    for i in range(150_000):  # distinct run ids, as a hostile page would send
        hub.receive(conn, json.dumps({"type": "frames", "run": f"x{i}", "samples": [75.0] * 10}))
    assert hub._reports == {}
    for _ in range(5_000):
        hub.receive(conn, json.dumps({"type": "latency", "run": "r1", "samples": [20.0] * 64}))
    assert [len(v) for v in hub._reports.values()] == [MAX_REPORTED]
    assert len(hub.take_reports("latency", "r1")) == MAX_REPORTED and hub._reports == {}
    seq = hub.show({"page": "summary"})
    for _ in range(10_000):
        hub.receive(conn, json.dumps({"type": "action", "seq": seq, "action": "next"}))
    assert hub._inbox.qsize() <= MAX_INBOX
    assert hub.wait(seq, frozenset({"action"}))["action"] == "next"


class SlowSocket:
    """A websocket on a busy machine: each write takes ``delay`` seconds; what was written, in order."""

    def __init__(self, delay: float) -> None:
        self.delay = delay
        self.written: list[Any] = []

    async def send_text(self, text: str) -> None:
        await asyncio.sleep(self.delay)
        msg = json.loads(text)
        self.written.append(msg.get("page", msg["type"]))

    async def send_bytes(self, data: bytes) -> None:
        await asyncio.sleep(self.delay)
        self.written.append(len(data))

    async def close(self, code: int) -> None:
        self.written.append(("closed", code))


def test_the_last_page_is_written_to_the_browser_before_the_server_may_stop() -> None:
    loop = asyncio.new_event_loop()
    threading.Thread(target=loop.run_forever, daemon=True).start()

    def on_loop(coro: Any, timeout: float = 10.0) -> Any:
        return asyncio.run_coroutine_threadsafe(coro, loop).result(timeout)

    async def shut_down() -> None:
        tasks = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)

    try:
        hub = Hub(loop=loop)
        slow = SlowSocket(0.2)
        first = hub.attach(slow)
        asyncio.run_coroutine_threadsafe(hub.pump(first), loop)
        hub.show({"page": "tlx"})
        hub.show({"page": "thanks"})
        assert hub.flush(timeout=10) is True
        assert slow.written == ["tlx", "thanks"]
        stalled = SlowSocket(60.0)  # a browser that stopped reading: flush gives up after its timeout
        asyncio.run_coroutine_threadsafe(hub.pump(hub.attach(stalled)), loop)
        hub.show({"page": "thanks"})
        assert hub.flush(timeout=0.3) is False and stalled.written == []
        on_loop(first.outbox.join())
        assert slow.written[2:] == ["replaced", ("closed", 4000)]
    finally:
        on_loop(shut_down())
        loop.call_soon_threadsafe(loop.stop)
