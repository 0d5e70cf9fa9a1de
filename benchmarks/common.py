"""Shared bits of the benchmark scripts: thread settings, tables, bars, JSON output.

Every script runs as a module from the repository root (``python -m benchmarks.learning``), so the
packages import as they do everywhere else. A script that prints a bar returns `exit_code(bars)`:
non-zero when any bar fails.
"""

from __future__ import annotations

import json
import os
import platform
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")

# Columns that record when or where something ran, not what the data are.
CLOCK_COLUMNS = frozenset({"created", "started", "ended", "submitted", "first_used", "time", "wall_time", "host",
                           "pid", "git_commit", "code_version", "step_period_ms", "step_jitter_p99_ms", "id",
                           "session_id"})


@dataclass(frozen=True)
class Bar:
    """One goal a benchmark checks: what it says, and whether it was met."""

    text: str
    met: bool

    def __str__(self) -> str:
        return f"{self.text}: {'PASS' if self.met else 'FAIL'}"


def exit_code(bars: Sequence[Bar]) -> int:
    """Print the bars; 0 when every one is met, 1 otherwise."""
    for bar in bars:
        print(bar)
    failed = [b for b in bars if not b.met]
    if failed:
        print(f"{len(failed)} of {len(bars)} bars FAILED")
    return 1 if failed else 0


def single_thread() -> None:
    """One torch thread, as a session runs: timings and results do not depend on the core count."""
    import torch

    torch.set_num_threads(1)


def table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A Markdown table (pastes into an issue note as it is)."""
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(headers))]
    lines = ["| " + " | ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) + " |" for row in cells]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def processor_model() -> str:
    """The CPU's model name (Linux: /proc/cpuinfo), else what `platform` says: another CPU can round a
    learning run differently, so a benchmark's numbers are this CPU's."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def write_json(path: Path, payload: dict[str, Any]) -> None:
    """``payload`` as JSON at ``path`` (its folder made where missing), after a record of the machine and the
    numerical libraries."""
    from study.software import software_versions

    payload = {"machine": {"python": platform.python_version(), "processor": processor_model(),
                           "cpus": os.cpu_count(), "software": software_versions()}, **payload}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload, indent=2))
    print(f"\nwrote {path}")


def data_digests(data_dir: Path) -> dict[str, str]:
    """sha256 per stored table without clock columns: equal digests, equal data."""
    import hashlib

    from study.tables import load_tables

    out = {}
    for name, frame in load_tables(data_dir).items():
        if name in ("sessions", "attempts", "events", "protocol_versions"):
            continue
        kept = frame[[c for c in frame.columns if c not in CLOCK_COLUMNS]]
        kept = kept.sort_values(list(kept.columns), kind="stable")
        out[name] = hashlib.sha256(kept.to_csv(index=False).encode()).hexdigest()
    return out


REPO = Path(__file__).resolve().parents[1]
LEGACY_CANDIDATES = (REPO.parent / "shared" / "legacy-2020", REPO.parents[1] / "shared" / "legacy-2020")


def legacy_2020() -> Path:
    """The 2020 human trials: ``../shared/legacy-2020`` beside the checkout (or beside a worktree's parent)."""
    return next((c for c in LEGACY_CANDIDATES if c.is_dir()), LEGACY_CANDIDATES[0])


def people_store(data_dir: Path | None, legacy: Path, tmp: Path) -> Path:
    """``data_dir``, an imported store of people, or (None) a fresh import of ``legacy`` under ``tmp``."""
    if data_dir is not None:
        return data_dir
    from study.importers.tips2020 import import_tips2020

    import_tips2020(legacy, tmp / "people")
    return tmp / "people"


LOOPBACK = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}  # with this, a one-machine Ray cluster binds to 127.0.0.1


def free_port() -> int:
    """A TCP port nobody listens on at the moment, on 127.0.0.1."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class LocalRayHead:
    """A real Ray head on loopback (``ray start --head --block`` in a short temporary directory) with
    ``num_cpus`` CPUs, for benchmarks and tests: ``with LocalRayHead(2) as head: ...``; stopped by
    SIGTERM. Drivers connect to ``head.address`` with ``head.env`` in their environment: the loopback
    setting and the cluster's authentication token (Ray >= 2.61 refuses to start a head without one)."""

    def __init__(self, num_cpus: int, timeout: float = 120.0) -> None:
        self.num_cpus, self.timeout = num_cpus, timeout

    def __enter__(self) -> LocalRayHead:
        import secrets
        import shutil
        import socket
        import subprocess
        import sys
        import tempfile
        import time

        self.port = free_port()
        self.temp = Path(tempfile.mkdtemp(prefix="ray-"))  # short: Ray's socket paths stay under 108 characters
        ray = Path(sys.executable).with_name("ray")
        self.env = dict(LOOPBACK, RAY_AUTH_MODE="token", RAY_AUTH_TOKEN=secrets.token_hex(32))
        self.log = (self.temp / "head.log").open("w")
        self.address = f"127.0.0.1:{self.port}"
        self.process = subprocess.Popen(
            [str(ray), "start", "--head", "--block", "--port", str(self.port), "--num-cpus", str(self.num_cpus),
             "--include-dashboard", "false", "--disable-usage-stats", "--temp-dir", str(self.temp)],
            env=dict(os.environ, **self.env), stdout=subprocess.DEVNULL, stderr=self.log)
        deadline = time.time() + self.timeout
        while time.time() < deadline and self.process.poll() is None:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", self.port)) == 0:
                    return self
            time.sleep(0.5)
        exited = self.process.poll() is not None
        said = (self.temp / "head.log").read_text()[-2000:] if exited else ""
        self.__exit__()
        shutil.rmtree(self.temp, ignore_errors=True)
        if exited:
            raise RuntimeError(f"the Ray head exited with status {self.process.returncode}: {said.strip()}")
        raise RuntimeError(f"the Ray head did not start within {self.timeout:.0f} s")

    def __exit__(self, *exc: object) -> None:
        import shutil
        import signal
        import subprocess

        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(60)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(10)
        self.log.close()
        shutil.rmtree(self.temp, ignore_errors=True)


# The simulated participants the shipped protocols had before the calibrated profile: the oracle
# teachers (action-space keys from an expert controller) varied between participants around the
# teacher defaults, as protocols/tips-corl2020.yaml's comment shows.
ORACLE_SIMULATED: dict[str, Any] = {
    "profile": "oracle", "teacher": {}, "tlx": {},
    "variation": {"reaction_delay": [1, 3], "feedback_probability": [0.7, 0.9], "error_probability": [0.02, 0.08]}}


def with_profile(protocol: Path, profile: Path | str | None, directory: Path,
                 learner: dict[str, dict[str, Any]] | None = None) -> Path:
    """A copy of ``protocol`` whose simulated participants are ``profile`` (a profile file, copied beside it;
    ``"oracle"``: `ORACLE_SIMULATED`; None: the protocol's own), written in ``directory``; ``learner``: per
    task, settings laid over its groups' overrides (the learner the people taught)."""
    import shutil

    import yaml

    directory.mkdir(parents=True, exist_ok=True)
    data = yaml.safe_load(protocol.read_text())
    if profile == "oracle":
        data["simulated"] = dict(ORACLE_SIMULATED)
    elif profile is not None:
        profile = Path(profile)
        shutil.copy(profile, directory / profile.name)
        data["simulated"] = {"profile": profile.name}
    elif data.get("simulated", {}).get("profile", "oracle") != "oracle":  # its own profile file goes with it
        own = Path(data["simulated"]["profile"])
        shutil.copy(own if own.is_absolute() else protocol.parent / own, directory / own.name)
        data["simulated"]["profile"] = own.name
    if learner:
        for group in data["tasks"]:
            group["overrides"] = {**group.get("overrides", {}), **learner.get(group["task"], {})}
    path = directory / protocol.name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path
