"""A scripted participant for the tests and the benchmark: the real CLI server, the real page in
headless Chromium (Debian's, never a downloaded one), driven with Playwright's sync API.
"""

from __future__ import annotations

import contextlib
import os
import re
import subprocess
import sys
import threading
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"]
ROOT = Path(__file__).resolve().parents[2]
URL_LINE = re.compile(r"the study page is (\S+)")


def launch_chromium(playwright: Any) -> Any:
    """Headless Chromium from /usr/bin/chromium."""
    return playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)


class StudyServer:
    """``python -m study_cli run --participant N ... --no-browser`` in a subprocess; its URL and output."""

    def __init__(self, protocol: Path, data_dir: Path, participant: int = 1, *extra: str, host: str | None = None,
                 port: int = 0) -> None:
        args = [sys.executable, "-m", "study_cli", "run", "--participant", str(participant), "--protocol",
                str(protocol), "--data-dir", str(data_dir), "--port", str(port), "--no-browser", *extra]
        if host is not None:
            args += ["--host", host]
        env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), SDL_VIDEODRIVER="dummy",
                   OMP_NUM_THREADS="1", COLUMNS="200", PYTHONUNBUFFERED="1")
        self.proc = subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True)
        self.lines: list[str] = []
        self.url: str | None = None
        self._got_url = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)
            match = URL_LINE.search(line)
            if match and self.url is None:
                self.url = match.group(1)
                self._got_url.set()
        self._got_url.set()

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def wait_url(self, timeout: float = 60.0) -> str:
        if not self._got_url.wait(timeout) or self.url is None:
            raise AssertionError(f"the study server printed no URL:\n{self.output}")
        return self.url

    def wait(self, timeout: float = 60.0) -> int:
        """The exit status, once the run has ended."""
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"the study server did not finish:\n{self.output}") from None

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5)

    def __enter__(self) -> StudyServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


class BrowserParticipant:
    """Drives the participant page: waits for pages, clicks, holds keys, fills the NASA-TLX."""

    def __init__(self, page: Any, shots: Path | None = None) -> None:
        self.page = page
        self.shots = shots
        self.n_shots = 0
        if shots is not None:
            shots.mkdir(parents=True, exist_ok=True)

    def state(self) -> dict[str, str]:
        """The page's ``data-*`` state: page, seq, condition, round, ready."""
        return self.page.evaluate("() => ({...document.body.dataset})")

    def wait_for(self, name: str, timeout: float = 90.0, **data: str) -> dict[str, str]:
        """Wait until page ``name`` is shown (with the given ``data-*`` values); the page's state."""
        selector = f'body[data-page="{name}"]' + "".join(f'[data-{k}="{v}"]' for k, v in data.items())
        self.page.wait_for_selector(selector, state="attached", timeout=timeout * 1000)
        return self.state()

    def wait_any(self, names: Iterable[str], timeout: float = 90.0) -> dict[str, str]:
        selector = ", ".join(f'body[data-page="{n}"]' for n in names)
        self.page.wait_for_selector(selector, state="attached", timeout=timeout * 1000)
        return self.state()

    def shot(self, name: str) -> Path | None:
        if self.shots is None:
            return None
        self.n_shots += 1
        path = self.shots / f"{self.n_shots:02d}-{name}.png"
        self.page.screenshot(path=str(path), full_page=True)
        return path

    def click(self, selector: str) -> None:
        self.page.click(selector)

    def hold(self, keys: Sequence[str], seconds: float) -> None:
        """Hold ``keys`` together for ``seconds`` (fewer if the episode ends), then release them."""
        from playwright.sync_api import TimeoutError as PlaywrightTimeout

        for key in keys:
            self.page.keyboard.down(key)
        # one wait inside the page, not a poll from here: polling loads the page's main thread
        with contextlib.suppress(PlaywrightTimeout):
            self.page.wait_for_selector('body:not([data-page="episode"])', state="attached", timeout=seconds * 1000)
        for key in reversed(keys):
            self.page.keyboard.up(key)

    def finish_episode(self, timeout: float = 90.0) -> dict[str, str]:
        return self.wait_any(("summary", "tlx"), timeout)

    def done(self) -> None:
        """Press "I'm done teaching" (in an episode or after one) and confirm."""
        page = self.state()["page"]
        self.click("#done" if page == "episode" else "#summary-done")
        self.page.wait_for_selector("#confirm[open]")
        self.click("#confirm-yes")

    def fill_tlx(self, ratings: dict[str, int], choices: dict[str, str] | None = None) -> None:
        """Choose the given values on the form (does not submit)."""
        for item, value in ratings.items():
            self.page.check(f'#tlx input[name="{item}"][value="{value}"]')
        for key, chosen in (choices or {}).items():
            self.page.check(f'#tlx input[name="{key}"][value="{chosen}"]')

    def submit_tlx(self) -> None:
        self.click("#tlx-submit")
