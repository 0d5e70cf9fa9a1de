"""Bad input through the real CLI: one located `error:` line and exit 2, never a traceback or a hang.

Protocols that used to validate and crash later (or hang the loader), and broken data directories
(a file, under a file, read-only, a full disk). A full disk and a read-only directory are real: a
small tmpfs where this process may mount one (root), else the file size limit and file permissions.
"""

from __future__ import annotations

import contextlib
import os
import resource
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from helpers import demo_data

from study.protocol import ProtocolError, load_protocol

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "protocols" / "demo.yaml"


def study(*args: str, timeout: float = 300, preexec: Callable[[], None] | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", COLUMNS="400")
    return subprocess.run([sys.executable, "-m", "study_cli", *args], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=timeout, preexec_fn=preexec)


def one_error_line(result: subprocess.CompletedProcess) -> str:
    assert result.returncode == 2, (result.returncode, result.stdout, result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert len(errors) == 1 and result.stderr.rstrip().endswith(errors[0]), result.stderr  # progress may precede
    return errors[0]


def demo_with(tmp_path: Path, name: str, change: Callable[[dict[str, Any]], None]) -> Path:
    data = demo_data()
    change(data)
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
    return path


# --------------------------------------------------------------------------- protocols that crashed later

def _override(group: int, **values: Any) -> Callable[[dict[str, Any]], None]:
    return lambda d: d["tasks"][group].setdefault("overrides", {}).update(values)


def _set(*path: Any, value: Any) -> Callable[[dict[str, Any]], None]:
    def change(d: dict[str, Any]) -> None:
        for part in path[:-1]:
            d = d.setdefault(part, {}) if isinstance(d, dict) else d[part]
        d[path[-1]] = value
    return change


MUTATIONS = {
    "cartpole_lander_features": (_override(0, features="lander_velocity"),
                                 "tasks[0].overrides.features", "not of CartPole-v1; allowed here: pole_tip"),
    "reacher_lander_features": (_override(1, features="lander_position"),
                                "tasks[1].overrides.features", "not of Reacher-v5; allowed here: fingertip"),
    "tlx_model_typo": (_set("simulated", "tlx", value={"nope": 1}),
                       "simulated.tlx.nope", "unknown NASA-TLX model parameter 'nope'; allowed: base"),
    "id_beyond_64_bits": (_set("tasks", 0, "participants", value=[2**70]),
                          "tasks[0].participants", "ids from 1 to 999999"),
    "arabic_indic_digit": (_set("tasks", 0, "participants", value="\u0663"),
                           "tasks[0].participants", "expected ids of ASCII digits"),
    "fullwidth_digits": (_set("tasks", 0, "participants", value="\uff11-\uff14"),
                         "tasks[0].participants", "expected ids of ASCII digits"),
    "infinite_error_constant": (_override(2, error_constant=float("inf")), "tasks[2].overrides.error_constant",
                                "inf is out of range; allowed: a number in (0, 100]"),
    "huge_n_explore": (_override(2, n_explore=10**30),
                       "tasks[2].overrides.n_explore", "allowed: an integer in [0, 1000000]"),
    "huge_max_per_condition": (_set("episodes", "max_per_condition", value=10**18),
                               "episodes.max_per_condition", "allowed: an integer in [1, 1000]"),
    "huge_evaluation_rollouts": (_set("episodes", "evaluation_rollouts", value=10**18),
                                 "episodes.evaluation_rollouts", "allowed: an integer in [1, 1000]"),
    "huge_reaction_delay": (_set("simulated", "variation", "reaction_delay", value=[1, 10**9]),
                            "simulated.variation.reaction_delay", "allowed: an integer in [0, 100]"),
}


def assert_located(line: str, path: Path, field: str, words: str) -> None:
    """``line`` is ``path:line:col: field: ...words...`` and its line holds the field (or its value)."""
    assert line.startswith(f"{path}:") and f": {field}: " in line and words in line, line
    row = int(line[len(str(path)) + 1:].split(":")[0])
    assert field.rsplit(".", 1)[-1].split("[")[0] in path.read_text().splitlines()[row - 1], line


@pytest.mark.parametrize("name", sorted(MUTATIONS))
def test_a_protocol_that_crashed_later_is_refused(tmp_path: Path, name: str) -> None:
    change, field, words = MUTATIONS[name]
    path = demo_with(tmp_path, name, change)
    with pytest.raises(ProtocolError) as refused:
        load_protocol(path)
    assert len(refused.value.issues) == 1
    assert_located(str(refused.value), path, field, words)


def test_the_cli_refuses_them_at_validate_with_one_located_line_each(tmp_path: Path) -> None:
    together = [n for n in sorted(MUTATIONS) if not MUTATIONS[n][1].startswith("tasks[0].participants")]
    path = demo_with(tmp_path, "all", lambda d: [MUTATIONS[n][0](d) for n in together])
    result = study("validate", str(path))
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    lines = result.stderr.removeprefix("error: ").splitlines()
    assert len(lines) == len(together), result.stderr
    for name in together:
        _, field, words = MUTATIONS[name]
        assert_located(next(line for line in lines if f": {field}: " in line), path, field, words)
    ids = demo_with(tmp_path, "ids", MUTATIONS["arabic_indic_digit"][0])
    line = one_error_line(study("validate", str(ids)))
    assert_located(line.removeprefix("error: "), ids, "tasks[0].participants", "ASCII digits")


def _bomb(levels: int) -> bytes:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, levels + 1)]
    return ("\n".join(lines) + "\n").encode()


HOSTILE_FILES = {
    "alias_bomb": (_bomb(12), "more than 100000 values (an alias bomb?)"),
    "recursive_alias": (b"name: &a [*a]\n", "refers to a collection that contains it"),
    "deep_nesting": (("x: " + "[" * 900 + "]" * 900 + "\n").encode(), "nests deeper than 24 levels"),
    "binary": (bytes(range(256)) * 4, "is not UTF-8 text"),
    "latin_1": (DEMO.read_text().replace("Welcome", "Willkommen \u00e0").encode("latin-1"), "byte 0xe0 is not UTF-8"),
    "utf_16": (DEMO.read_text().encode("utf-16"), "the file is UTF-16 text; save it as UTF-8"),
    "nul_byte": (DEMO.read_text().replace("seed: 7", "seed: 7\x00").encode(), "contains a NUL byte"),
    "huge_integer": (DEMO.read_text().replace("seed: 7", "seed: " + "9" * 5000).encode(), "more than 100 digits"),
    "impossible_date": (DEMO.read_text().replace("seed: 7", "seed: 2001-13-45").encode(), "month must be in 1..12"),
}


@pytest.mark.parametrize("name", sorted(HOSTILE_FILES))
def test_a_hostile_file_is_one_located_error_at_once(tmp_path: Path, name: str) -> None:
    content, words = HOSTILE_FILES[name]
    path = tmp_path / f"{name}.yaml"
    path.write_bytes(content)
    started = time.perf_counter()
    with pytest.raises(ProtocolError) as refused:
        load_protocol(path)
    assert time.perf_counter() - started < 2.0
    [issue] = refused.value.issues
    assert words in issue.message and issue.source == str(path) and issue.line and issue.column, issue


@pytest.mark.parametrize("name", ["alias_bomb", "binary"])
def test_the_cli_gives_one_located_line_for_a_hostile_file(tmp_path: Path, name: str) -> None:
    path = tmp_path / f"{name}.yaml"
    path.write_bytes(HOSTILE_FILES[name][0])
    line = one_error_line(study("validate", str(path), timeout=120))
    assert HOSTILE_FILES[name][1] in line and line.startswith(f"error: {path}:"), line
    assert line.split(":")[2].isdigit() and line.split(":")[3].isdigit(), line  # line and column


def test_an_error_on_line_100_prints_its_line_number(tmp_path: Path) -> None:
    path = tmp_path / "long.yaml"
    path.write_text("# a comment\n" * 99 + "seed: [1\n")
    line = one_error_line(study("validate", str(path)))
    assert line.startswith(f"error: {path}:101:1: YAML syntax error"), line


def test_a_label_with_markup_is_printed_as_written(tmp_path: Path) -> None:
    def change(d: dict[str, Any]) -> None:
        d["tasks"] = [{"task": "cartpole", "participants": 1}]
        d["conditions"] = [c for c in d["conditions"] if c["id"] == "teleop_action"]
        d["conditions"][0]["label"] = "Teach [/nope] it [bold]now\\"
        d["episodes"] = {"max_per_condition": 1, "evaluation_rollouts": 1, "practice": 0}
    path = demo_with(tmp_path, "markup", change)
    result = study("run", "--participant", "1", "--simulated", "--protocol", str(path), "--data-dir",
                   str(tmp_path / "data"))
    assert result.returncode == 0, result.stderr
    assert "Teach [/nope] it [bold]now\\ (teleop_action, part 1)" in result.stderr


# --------------------------------------------------------------------------- broken data directories

def tiny(tmp_path: Path) -> Path:
    def change(d: dict[str, Any]) -> None:
        d["tasks"] = [{"task": "cartpole", "participants": 1}]
        d["episodes"] = {"max_per_condition": 2, "evaluation_rollouts": 1, "practice": 1}
    return demo_with(tmp_path, "tiny", change)


def run_one(protocol: Path, data: Path, preexec: Callable[[], None] | None = None) -> subprocess.CompletedProcess:
    return study("run", "--participant", "1", "--simulated", "--protocol", str(protocol), "--data-dir", str(data),
                 preexec=preexec)


def can_mount() -> bool:
    if os.geteuid() != 0:
        return False
    probe = Path(f"/tmp/study-mount-probe-{os.getpid()}")
    probe.mkdir(exist_ok=True)
    try:
        ok = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(probe)],
                            capture_output=True).returncode == 0
        if ok:
            subprocess.run(["umount", str(probe)], check=True)
        return ok
    finally:
        probe.rmdir()


MOUNTS = can_mount()


@contextlib.contextmanager
def tmpfs(path: Path, size: str, *options: str) -> Iterator[Path]:
    path.mkdir(parents=True, exist_ok=True)
    subprocess.run(["mount", "-t", "tmpfs", "-o", ",".join((f"size={size}", *options)), "tmpfs", str(path)],
                   check=True)
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=True)


def test_a_data_directory_that_is_a_file_or_under_one(tmp_path: Path) -> None:
    protocol = tiny(tmp_path)
    a_file = tmp_path / "a-file"
    a_file.write_text("not a directory")
    line = one_error_line(run_one(protocol, a_file))
    assert f"the data directory {a_file} is a file, not a directory" in line
    line = one_error_line(run_one(protocol, a_file / "data"))
    assert f"{a_file / 'data'} cannot be created: {a_file} is a file" in line
    assert a_file.read_text() == "not a directory"


def test_a_read_only_data_directory(tmp_path: Path) -> None:
    protocol = tiny(tmp_path)
    with contextlib.ExitStack() as stack:
        if MOUNTS:
            place = stack.enter_context(tmpfs(tmp_path / "ro", "1m", "ro"))
        elif os.geteuid() != 0:
            place = tmp_path / "ro"
            place.mkdir()
            place.chmod(0o555)
            stack.callback(place.chmod, 0o755)
        else:
            pytest.skip("root without mount: no directory is read-only to this process")
        line = one_error_line(run_one(protocol, place / "data"))
        assert "it is read-only; the study needs a writable directory" in line, line


def completed_rows(data: Path) -> list[tuple]:
    db = sqlite3.connect(data / "study.db")
    try:
        return db.execute("SELECT id, return, length FROM episodes WHERE status = 'completed' ORDER BY id").fetchall()
    except sqlite3.OperationalError:  # the disk was full before the tables were made
        return []
    finally:
        db.close()


@pytest.mark.parametrize("space_kib", [112, 400])  # full while creating the store; while writing a checkpoint
def test_a_full_disk_is_one_error_and_the_same_command_resumes(tmp_path: Path, space_kib: int) -> None:
    protocol = tiny(tmp_path)
    with contextlib.ExitStack() as stack:
        if MOUNTS:
            disk = stack.enter_context(tmpfs(tmp_path / "disk", "2m"))
            filler = disk / "filler"
            filler.write_bytes(b"\0" * (2048 - space_kib) * 1024)  # less space left than the run needs
            limit = None
        else:  # the file size limit: writes beyond it fail as a full disk's do
            disk, filler = tmp_path / "disk", None
            size = space_kib * 1024
            limit = lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))  # noqa: E731
        data = disk / "data"
        first = run_one(protocol, data, preexec=limit)
        line = one_error_line(first)
        assert line.startswith("error: cannot write the ") and "free some space" in line, line
        assert not list(data.rglob("*.tmp*")), "a half-written checkpoint was left"
        kept = completed_rows(data)
        assert space_kib < 200 or kept, "the disk filled before any episode: the checkpoint path was not tried"
        if filler is not None:
            filler.unlink()  # space is freed
        stale = data / "checkpoints" / "p001" / "cartpole" / "a1" / "tips.ep000.tmp99999"  # the set's own folder
        stale.parent.mkdir(parents=True, exist_ok=True)
        stale.write_bytes(b"half a checkpoint")
        again = run_one(protocol, data)
        assert again.returncode == 0, again.stderr
        rows = completed_rows(data)
        assert rows[:len(kept)] == kept  # nothing finished before the full disk changed
        db = sqlite3.connect(data / "study.db")
        assert db.execute("SELECT status FROM attempts").fetchone()[0] == "completed"
        assert len(rows) == 1 + 4 * 2
        db.close()
        assert not stale.exists()


def test_status_without_a_store_says_so(tmp_path: Path) -> None:
    line = one_error_line(study("status", "--protocol", str(tiny(tmp_path)), "--data-dir", str(tmp_path / "none")))
    assert f"no study data in {tmp_path / 'none'} (no study.db)" in line
