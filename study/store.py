"""The study's SQLite store: one file per study, written by this module alone.

Layout of a data directory::

    study.db               the truth (WAL journal)
    checkpoints/p007/a1/   agent (+ simulated participant) state after the last finished episode
    locks/p007.lock        held while participant 7 is being run

Guarantees:

- Steps are flushed at least every ``flush_seconds`` (1 s) during an episode, so a crash loses
  at most about a second of steps; they stay in the database, marked with their episode.
- A finished episode is committed in one transaction with its evaluation and never rewritten.
- An episode that was running when the process died is marked ``interrupted`` (kept, never
  deleted); the episode is then run again from its start under a new row.
- The checkpoint after episode k is written atomically (temp file + rename) *before* episode k
  is committed; resuming loads the checkpoint of the last committed episode. The participant's
  go-on decision after episode k is saved with their state (``*.decision.pt``) before it is stored
  in the database. Older checkpoints of a condition are removed once a newer episode is committed
  (they are derived state: the stored steps and evaluations are the data).
- A session whose process died stays ``running`` until the participant is run again; it is then
  marked ``interrupted``.
- ``--redo`` starts a new attempt of a participant; earlier attempts stay in the store.
- The protocol's text and hash are stored; a changed protocol is refused unless allowed, and
  then stored as a new version beside the old.
"""

from __future__ import annotations

import contextlib
import fcntl
import io
import json
import os
import socket
import sqlite3
import tempfile
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

from study import faults

SCHEMA_VERSION = 1
DB_NAME = "study.db"
PRACTICE = "__practice__"

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS protocol_versions (
    hash TEXT PRIMARY KEY, name TEXT NOT NULL, text TEXT NOT NULL, canonical TEXT NOT NULL,
    first_used TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS participants (
    participant INTEGER PRIMARY KEY, task TEXT NOT NULL, sequence_index INTEGER NOT NULL,
    conditions TEXT NOT NULL, seed INTEGER NOT NULL, created TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS attempts (
    participant INTEGER NOT NULL REFERENCES participants(participant), attempt INTEGER NOT NULL,
    simulated INTEGER NOT NULL, status TEXT NOT NULL, started TEXT NOT NULL, ended TEXT,
    PRIMARY KEY (participant, attempt));
CREATE TABLE IF NOT EXISTS sessions (
    id INTEGER PRIMARY KEY AUTOINCREMENT, participant INTEGER NOT NULL, attempt INTEGER NOT NULL,
    protocol_hash TEXT NOT NULL REFERENCES protocol_versions(hash), code_version TEXT NOT NULL,
    git_commit TEXT, host TEXT NOT NULL, pid INTEGER NOT NULL, simulated INTEGER NOT NULL,
    max_episodes INTEGER NOT NULL, started TEXT NOT NULL, ended TEXT, status TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS conditions (
    participant INTEGER NOT NULL, attempt INTEGER NOT NULL, condition TEXT NOT NULL,
    position INTEGER NOT NULL, method TEXT NOT NULL, space TEXT NOT NULL, status TEXT NOT NULL,
    stop_reason TEXT, started TEXT, ended TEXT,
    PRIMARY KEY (participant, attempt, condition));
CREATE TABLE IF NOT EXISTS episodes (
    id INTEGER PRIMARY KEY AUTOINCREMENT, participant INTEGER NOT NULL, attempt INTEGER NOT NULL,
    condition TEXT NOT NULL, episode INTEGER NOT NULL, practice INTEGER NOT NULL,
    seed INTEGER NOT NULL, status TEXT NOT NULL, session_id INTEGER NOT NULL REFERENCES sessions(id),
    return REAL, length INTEGER, feedback_steps INTEGER, terminated INTEGER,
    participant_stopped INTEGER, timing TEXT, started TEXT NOT NULL, ended TEXT);
CREATE UNIQUE INDEX IF NOT EXISTS one_completed_episode ON episodes
    (participant, attempt, condition, episode) WHERE status = 'completed';
CREATE TABLE IF NOT EXISTS steps (
    episode_id INTEGER NOT NULL REFERENCES episodes(id), t INTEGER NOT NULL,
    obs BLOB NOT NULL, action BLOB NOT NULL, feedback BLOB, reward REAL NOT NULL,
    demonstrated INTEGER NOT NULL, terminated INTEGER NOT NULL, truncated INTEGER NOT NULL,
    wall_time REAL NOT NULL, PRIMARY KEY (episode_id, t)) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS evaluations (
    episode_id INTEGER PRIMARY KEY REFERENCES episodes(id), mean_return REAL NOT NULL,
    returns TEXT NOT NULL, seeds TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS questionnaires (
    participant INTEGER NOT NULL, attempt INTEGER NOT NULL, condition TEXT NOT NULL,
    instrument TEXT NOT NULL, scale TEXT NOT NULL, answers TEXT NOT NULL, submitted TEXT NOT NULL,
    PRIMARY KEY (participant, attempt, condition, instrument));
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY AUTOINCREMENT, session_id INTEGER, time TEXT NOT NULL,
    kind TEXT NOT NULL, detail TEXT NOT NULL);
"""


class StoreError(Exception):
    """A refusal of the store: a clear sentence for the person at the terminal."""


def now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def to_blob(x: Any, dtype: type = np.float32) -> bytes:
    return np.asarray(x, dtype=dtype).tobytes()


@dataclass(frozen=True)
class EpisodeKey:
    participant: int
    attempt: int
    condition: str
    episode: int


class ParticipantLock:
    """An exclusive lock on one participant across processes (released by the OS on any death)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(self._fd, 64, 0).decode(errors="replace").strip() or "unknown"
            os.close(self._fd)
            raise StoreError(f"participant is being run by another process (pid {holder}); "
                             "wait for it to finish or stop it first") from None
        os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, str(os.getpid()).encode(), 0)

    def release(self) -> None:
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)


class Store:
    """Read and write access to one study's data directory."""

    def __init__(self, data_dir: Path | str, *, flush_seconds: float | None = None, create: bool = True) -> None:
        self.data_dir = Path(data_dir)
        self.path = self.data_dir / DB_NAME
        if not create and not self.path.exists():
            raise StoreError(f"no study data in {self.data_dir} (no {DB_NAME})")
        writable_directory(self.data_dir)
        self.flush_seconds = faults.flush_seconds(1.0) if flush_seconds is None else flush_seconds
        self.db = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
        self.db.row_factory = sqlite3.Row
        try:
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=NORMAL")
            self.db.execute("PRAGMA foreign_keys=ON")
            with self.transaction():
                for statement in _statements():
                    self.db.execute(statement)
                self.db.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
        except StoreError:
            raise
        except sqlite3.DatabaseError as exc:
            if isinstance(exc, sqlite3.OperationalError) and "full" in str(exc):
                raise self._write_error(exc) from None
            raise StoreError(f"{self.path} is not a readable study database: {exc}") from None
        version = self.db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
        if version is None or int(version[0]) != SCHEMA_VERSION:
            raise StoreError(f"{self.path}: schema version {version and version[0]}, "
                             f"this code reads version {SCHEMA_VERSION}")
        self._pending_steps: list[tuple] = []
        self._last_flush = time.perf_counter()

    # ------------------------------------------------------------------ plumbing

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """One atomic write: everything inside commits together or not at all.

        A write the disk refuses (full, read-only, gone) is a `StoreError` that names the file; what
        was committed before stays, and the same command resumes once the disk is fixed.
        """
        try:
            self.db.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError as exc:
            raise self._write_error(exc) from None
        try:
            yield self.db
            self.db.execute("COMMIT")
        except BaseException as exc:
            with contextlib.suppress(sqlite3.Error):  # SQLite may have rolled back already (a full disk)
                self.db.execute("ROLLBACK")
            if isinstance(exc, sqlite3.OperationalError):
                raise self._write_error(exc) from None
            raise

    def _write_error(self, exc: sqlite3.OperationalError) -> StoreError:
        hint = ("free some space and run the same command again: it resumes from the last finished episode"
                if "full" in str(exc) or "I/O" in str(exc) else "the same command resumes once this is fixed")
        return StoreError(f"cannot write the study database {self.path}: {exc}; {hint}")

    def close(self) -> None:
        try:
            self.flush_steps()
        finally:
            self.db.close()

    def lock_participant(self, participant: int) -> ParticipantLock:
        return ParticipantLock(self.data_dir / "locks" / f"p{participant:03d}.lock")

    # ------------------------------------------------------------------ protocol

    def protocol_versions(self) -> list[sqlite3.Row]:
        return self.db.execute("SELECT * FROM protocol_versions ORDER BY first_used").fetchall()

    def record_protocol(self, name: str, digest: str, text: str, canonical: dict) -> None:
        with self.transaction():
            self.db.execute("INSERT OR IGNORE INTO protocol_versions VALUES (?, ?, ?, ?, ?)",
                            (digest, name, text, json.dumps(canonical, sort_keys=True), now()))

    def has_data(self) -> bool:
        return self.db.execute("SELECT 1 FROM episodes LIMIT 1").fetchone() is not None

    # ------------------------------------------------------------------ participants and attempts

    def ensure_participant(self, participant: int, task: str, sequence_index: int,
                           conditions: Sequence[str], seed: int) -> None:
        """Record the participant's assignment; refuse if it differs from the stored one."""
        row = self.db.execute("SELECT * FROM participants WHERE participant = ?", (participant,)).fetchone()
        stored = (task, sequence_index, json.dumps(list(conditions)), seed)
        if row is None:
            with self.transaction():
                self.db.execute("INSERT INTO participants VALUES (?, ?, ?, ?, ?, ?)",
                                (participant, *stored, now()))
        elif (row["task"], row["sequence_index"], row["conditions"], row["seed"]) != stored:
            raise StoreError(
                f"participant {participant} was assigned task {row['task']}, order "
                f"{' -> '.join(json.loads(row['conditions']))}, seed {row['seed']}; the protocol now gives "
                f"{task}, {' -> '.join(conditions)}, seed {seed}. Refusing to mix them.")

    def latest_attempt(self, participant: int) -> sqlite3.Row | None:
        return self.db.execute("SELECT * FROM attempts WHERE participant = ? ORDER BY attempt DESC LIMIT 1",
                               (participant,)).fetchone()

    def new_attempt(self, participant: int, simulated: bool) -> int:
        with self.transaction():
            row = self.db.execute("SELECT COALESCE(MAX(attempt), 0) FROM attempts WHERE participant = ?",
                                  (participant,)).fetchone()
            attempt = int(row[0]) + 1
            self.db.execute("INSERT INTO attempts VALUES (?, ?, ?, 'running', ?, NULL)",
                            (participant, attempt, int(simulated), now()))
        return attempt

    def finish_attempt(self, participant: int, attempt: int) -> None:
        with self.transaction():
            self.db.execute("UPDATE attempts SET status = 'completed', ended = ? "
                            "WHERE participant = ? AND attempt = ?", (now(), participant, attempt))

    # ------------------------------------------------------------------ sessions and events

    def begin_session(self, participant: int, attempt: int, protocol_hash: str, code_version: str,
                      git_commit: str | None, simulated: bool, max_episodes: int) -> int:
        with self.transaction():
            cur = self.db.execute(
                "INSERT INTO sessions (participant, attempt, protocol_hash, code_version, git_commit, host, "
                "pid, simulated, max_episodes, started, status) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, 'running')",
                (participant, attempt, protocol_hash, code_version, git_commit, socket.gethostname(),
                 os.getpid(), int(simulated), max_episodes, now()))
        return int(cur.lastrowid)

    def close_stale_sessions(self, participant: int) -> int:
        """Sessions of ``participant`` still marked running (their process died): mark them interrupted,
        ended at the last time they wrote an episode. Call with the participant's lock held."""
        with self.transaction():
            cur = self.db.execute(
                "UPDATE sessions SET status = 'interrupted', ended = (SELECT MAX(COALESCE(e.ended, e.started)) "
                "FROM episodes e WHERE e.session_id = sessions.id) WHERE participant = ? AND status = 'running'",
                (participant,))
        return cur.rowcount

    def end_session(self, session_id: int, status: str) -> None:
        self.flush_steps()
        with self.transaction():
            self.db.execute("UPDATE sessions SET ended = ?, status = ? WHERE id = ?", (now(), status, session_id))

    def protocol_hashes_used(self) -> set[str]:
        return {r[0] for r in self.db.execute("SELECT DISTINCT protocol_hash FROM sessions")}

    def log_event(self, session_id: int | None, kind: str, **detail: Any) -> None:
        with self.transaction():
            self.db.execute("INSERT INTO events (session_id, time, kind, detail) VALUES (?, ?, ?, ?)",
                            (session_id, now(), kind, json.dumps(detail, default=str)))

    # ------------------------------------------------------------------ conditions

    def condition_row(self, participant: int, attempt: int, condition: str) -> sqlite3.Row | None:
        return self.db.execute("SELECT * FROM conditions WHERE participant = ? AND attempt = ? AND condition = ?",
                               (participant, attempt, condition)).fetchone()

    def begin_condition(self, participant: int, attempt: int, condition: str, position: int,
                        method: str, space: str) -> None:
        with self.transaction():
            self.db.execute(
                "INSERT OR IGNORE INTO conditions VALUES (?, ?, ?, ?, ?, ?, 'running', NULL, ?, NULL)",
                (participant, attempt, condition, position, method, space, now()))

    def set_stop_reason(self, participant: int, attempt: int, condition: str, stop_reason: str) -> None:
        """Record at once that the participant ended the condition (the questionnaire may follow)."""
        with self.transaction():
            self.db.execute("UPDATE conditions SET stop_reason = ? WHERE participant = ? AND attempt = ? "
                            "AND condition = ?", (stop_reason, participant, attempt, condition))

    def finish_condition(self, participant: int, attempt: int, condition: str, stop_reason: str) -> None:
        with self.transaction():
            self.db.execute("UPDATE conditions SET status = 'completed', stop_reason = ?, ended = ? "
                            "WHERE participant = ? AND attempt = ? AND condition = ?",
                            (stop_reason, now(), participant, attempt, condition))

    # ------------------------------------------------------------------ episodes and steps

    def completed_episodes(self, participant: int, attempt: int, condition: str) -> list[sqlite3.Row]:
        return self.db.execute(
            "SELECT * FROM episodes WHERE participant = ? AND attempt = ? AND condition = ? "
            "AND status = 'completed' ORDER BY episode", (participant, attempt, condition)).fetchall()

    def begin_episode(self, key: EpisodeKey, seed: int, practice: bool, session_id: int) -> int:
        """A new episode row; any earlier unfinished row of the same episode becomes 'interrupted'."""
        with self.transaction():
            self.db.execute(
                "UPDATE episodes SET status = 'interrupted' WHERE participant = ? AND attempt = ? "
                "AND condition = ? AND episode = ? AND status = 'running'",
                (key.participant, key.attempt, key.condition, key.episode))
            cur = self.db.execute(
                "INSERT INTO episodes (participant, attempt, condition, episode, practice, seed, status, "
                "session_id, started) VALUES (?, ?, ?, ?, ?, ?, 'running', ?, ?)",
                (key.participant, key.attempt, key.condition, key.episode, int(practice), seed, session_id, now()))
        return int(cur.lastrowid)

    def episode(self, episode_id: int) -> sqlite3.Row:
        return self.db.execute("SELECT * FROM episodes WHERE id = ?", (episode_id,)).fetchone()

    def record_decision(self, episode_id: int, stopped: bool) -> None:
        """Whether the participant stopped after this (completed) episode."""
        with self.transaction():
            self.db.execute("UPDATE episodes SET participant_stopped = ? WHERE id = ?", (int(stopped), episode_id))

    def evaluation_mean(self, episode_id: int) -> float | None:
        """The mean return of the policy evaluation after an episode (None when there was none)."""
        row = self.db.execute("SELECT mean_return FROM evaluations WHERE episode_id = ?", (episode_id,)).fetchone()
        return None if row is None else float(row[0])

    def evaluation_means(self, participant: int, attempt: int, condition: str) -> list[float]:
        """The policy evaluations of a condition's completed episodes, in episode order."""
        rows = self.db.execute(
            "SELECT v.mean_return FROM evaluations v JOIN episodes e ON e.id = v.episode_id WHERE e.participant = ? "
            "AND e.attempt = ? AND e.condition = ? ORDER BY e.episode", (participant, attempt, condition))
        return [float(r[0]) for r in rows]

    def mark_interrupted(self, episode_id: int, reason: str) -> None:
        """An episode that will not finish (connection lost, Ctrl-C): kept, marked, run again later."""
        self.flush_steps()
        with self.transaction():
            self.db.execute("UPDATE episodes SET status = 'interrupted', ended = ?, timing = ? "
                            "WHERE id = ? AND status = 'running'",
                            (now(), json.dumps({"interrupted": reason}), episode_id))

    def add_step(self, episode_id: int, t: int, obs: np.ndarray, action: Any, feedback: np.ndarray | None,
                 reward: float, demonstrated: bool, terminated: bool, truncated: bool, wall_time: float) -> None:
        """Queue one step; queued steps are written at least every ``flush_seconds``."""
        self._pending_steps.append((
            episode_id, t, to_blob(obs), to_blob(action), None if feedback is None else to_blob(feedback, np.int8),
            float(reward), int(demonstrated), int(terminated), int(truncated), wall_time))
        if time.perf_counter() - self._last_flush >= self.flush_seconds:
            self.flush_steps()

    def flush_steps(self) -> None:
        if self._pending_steps:
            with self.transaction():
                self._insert_steps()
            faults.reached("steps_flushed")
        self._last_flush = time.perf_counter()

    def _insert_steps(self) -> None:
        self.db.executemany("INSERT INTO steps VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", self._pending_steps)
        self._pending_steps = []

    def finish_episode(self, episode_id: int, *, episode_return: float, length: int, feedback_steps: int,
                       terminated: bool, participant_stopped: bool | None, timing: dict[str, Any],
                       evaluation: tuple[Sequence[int], Sequence[float]] | None) -> None:
        """Commit the episode, its remaining steps and its evaluation in one transaction."""
        with self.transaction():
            self._insert_steps()
            self.db.execute(
                "UPDATE episodes SET status = 'completed', return = ?, length = ?, feedback_steps = ?, "
                "terminated = ?, participant_stopped = ?, timing = ?, ended = ? WHERE id = ?",
                (episode_return, length, feedback_steps, int(terminated),
                 None if participant_stopped is None else int(participant_stopped),
                 json.dumps(timing), now(), episode_id))
            if evaluation is not None:
                seeds, returns = evaluation
                self.db.execute("INSERT INTO evaluations VALUES (?, ?, ?, ?)",
                                (episode_id, float(np.mean(returns)), json.dumps([float(r) for r in returns]),
                                 json.dumps([int(s) for s in seeds])))
        self._last_flush = time.perf_counter()

    # ------------------------------------------------------------------ questionnaires

    def questionnaire(self, participant: int, attempt: int, condition: str, instrument: str) -> sqlite3.Row | None:
        return self.db.execute(
            "SELECT * FROM questionnaires WHERE participant = ? AND attempt = ? AND condition = ? "
            "AND instrument = ?", (participant, attempt, condition, instrument)).fetchone()

    def save_questionnaire(self, participant: int, attempt: int, condition: str, instrument: str,
                           scale: str, answers: dict[str, Any]) -> None:
        """Store the raw answers; a second submission for the same condition is refused."""
        try:
            with self.transaction():
                self.db.execute("INSERT INTO questionnaires VALUES (?, ?, ?, ?, ?, ?, ?)",
                                (participant, attempt, condition, instrument, scale,
                                 json.dumps(answers, sort_keys=True), now()))
        except sqlite3.IntegrityError:
            raise StoreError(f"participant {participant} already answered {instrument} for {condition}; "
                             "answers are never overwritten") from None

    # ------------------------------------------------------------------ checkpoints

    def checkpoint_dir(self, participant: int, attempt: int) -> Path:
        return self.data_dir / "checkpoints" / f"p{participant:03d}" / f"a{attempt}"

    def checkpoint_path(self, participant: int, attempt: int, condition: str, episode: int) -> Path:
        return self.checkpoint_dir(participant, attempt) / f"{condition}.ep{episode:03d}.pt"

    def save_checkpoint(self, participant: int, attempt: int, condition: str, episode: int,
                        state: dict[str, Any]) -> Path:
        """Write the state after ``episode`` atomically: a reader sees the old file or the new one."""
        self.remove_stale_checkpoints(participant, attempt)
        return _write_atomic(self.checkpoint_path(participant, attempt, condition, episode), state)

    def remove_stale_checkpoints(self, participant: int, attempt: int) -> None:
        """Remove half-written checkpoints (``*.tmp<pid>``) of a run that died while writing one.

        Only the process that holds the participant's lock writes its checkpoints, so any such file
        in its directory is left over.
        """
        for stale in self.checkpoint_dir(participant, attempt).glob("*.tmp*"):
            stale.unlink(missing_ok=True)

    def load_checkpoint(self, participant: int, attempt: int, condition: str, episode: int) -> dict[str, Any]:
        path = self.checkpoint_path(participant, attempt, condition, episode)
        if not path.exists():
            raise StoreError(f"cannot resume: the checkpoint {path} after episode {episode + 1} is missing")
        return torch.load(path, weights_only=False)

    def decision_path(self, participant: int, attempt: int, condition: str, episode: int) -> Path:
        return self.checkpoint_dir(participant, attempt) / f"{condition}.ep{episode:03d}.decision.pt"

    def save_decision(self, participant: int, attempt: int, condition: str, episode: int,
                      state: dict[str, Any]) -> Path:
        """The participant's go-on decision after ``episode`` and their state after making it (atomic).

        Written before the decision is stored in the database: a resume that finds the file but not
        the database row takes the decision from here instead of asking the participant again.
        """
        return _write_atomic(self.decision_path(participant, attempt, condition, episode), state)

    def load_decision(self, participant: int, attempt: int, condition: str, episode: int) -> dict[str, Any] | None:
        path = self.decision_path(participant, attempt, condition, episode)
        return torch.load(path, weights_only=False) if path.exists() else None

    def prune_checkpoints(self, participant: int, attempt: int, condition: str, keep_episode: int) -> None:
        """Remove this condition's checkpoints and decisions older than ``keep_episode`` (derived state)."""
        for path in self.checkpoint_dir(participant, attempt).glob(f"{condition}.ep*.pt"):
            if int(path.name.rsplit(".ep", 1)[1][:3]) < keep_episode:
                path.unlink()


def _write_atomic(path: Path, state: dict[str, Any]) -> Path:
    """torch.save ``state`` to ``path`` through a synced temporary file and a rename; a failed write
    leaves no temporary file and is one StoreError saying how to go on."""
    buffer = io.BytesIO()
    torch.save(state, buffer)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            f.write(buffer.getvalue())
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise StoreError(f"cannot write the checkpoint {path}: {exc.strerror or exc}; free some space (or fix "
                         "the directory) and run the same command again: it resumes from the last finished "
                         "episode") from None
    return path


def writable_directory(path: Path) -> None:
    """Create ``path`` if needed and make sure files can be written in it; StoreError saying what is wrong."""
    where = f"the data directory {path}"
    if path.exists() and not path.is_dir():
        raise StoreError(f"{where} is a file, not a directory; choose another --data-dir")
    parent = next((p for p in path.parents if p.exists()), None)
    if not path.exists() and parent is not None and not parent.is_dir():
        raise StoreError(f"{where} cannot be created: {parent} is a file, not a directory; choose another --data-dir")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        reason = "it is read-only" if exc.errno in (13, 30) else exc.strerror or str(exc)
        raise StoreError(f"cannot write in {where}: {reason}; the study needs a writable directory "
                         "(check its permissions, or choose another --data-dir)") from None


def _statements() -> list[str]:
    return [s.strip() for s in SCHEMA.split(";") if s.strip()]


def open_readonly(data_dir: Path | str) -> sqlite3.Connection:
    """A read-only connection to a study database (for status, export and analysis)."""
    path = Path(data_dir) / DB_NAME
    if not path.exists():
        raise StoreError(f"no study data in {data_dir} (no {DB_NAME}): nobody has been run with this data "
                         "directory yet; check --data-dir (or the protocol's data_dir)")
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=60.0)
    db.row_factory = sqlite3.Row
    try:
        db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"{path} is not a readable study database: {exc}") from None
    return db


class StoreReader:
    """Read-only queries of a study database (status, export, analysis); it never writes.

    Use as a context manager, or call `close`.
    """

    def __init__(self, data_dir: Path | str) -> None:
        self.data_dir = Path(data_dir)
        self.db = open_readonly(data_dir)

    def __enter__(self) -> StoreReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.db.close()

    # ---- whole tables, as pandas frames (what `study.tables` turns into tidy tables)

    def frame(self, sql: str) -> pd.DataFrame:
        return pd.read_sql_query(sql, self.db)

    def raw_tables(self, include_steps: bool, include_unfinished: bool) -> dict[str, pd.DataFrame]:
        """Every table, rows in key order; episodes (and their steps) completed only unless asked."""
        status = "" if include_unfinished else "WHERE e.status = 'completed'"
        tables = {
            "participants": self.frame("SELECT * FROM participants ORDER BY participant"),
            "attempts": self.frame("SELECT * FROM attempts ORDER BY participant, attempt"),
            "sessions": self.frame("SELECT * FROM sessions ORDER BY id"),
            "conditions": self.frame("SELECT * FROM conditions ORDER BY participant, attempt, position"),
            "episodes": self.frame(
                f"SELECT e.* FROM episodes e {status} ORDER BY participant, attempt, condition, episode, id"),
            "evaluations": self.frame(
                "SELECT e.participant, e.attempt, e.condition, e.episode, v.mean_return, v.returns, v.seeds "
                "FROM evaluations v JOIN episodes e ON e.id = v.episode_id "
                "ORDER BY e.participant, e.attempt, e.condition, e.episode"),
            "questionnaires": self.frame("SELECT * FROM questionnaires ORDER BY participant, attempt, condition"),
            "events": self.frame("SELECT * FROM events ORDER BY id"),
            "protocol_versions": self.frame(
                "SELECT hash, name, first_used, text FROM protocol_versions ORDER BY first_used"),
        }
        if include_steps:
            tables["steps"] = self.frame(
                f"SELECT e.participant, e.attempt, e.condition, e.episode, e.status AS episode_status, s.* "
                f"FROM steps s JOIN episodes e ON e.id = s.episode_id {status} "
                f"ORDER BY e.participant, e.attempt, e.condition, e.episode, e.id, s.t")
        return tables

    # ---- small questions

    def latest_attempt(self, participant: int) -> sqlite3.Row | None:
        return self.db.execute("SELECT * FROM attempts WHERE participant = ? ORDER BY attempt DESC LIMIT 1",
                               (participant,)).fetchone()

    def conditions(self, participant: int, attempt: int) -> list[sqlite3.Row]:
        return self.db.execute("SELECT * FROM conditions WHERE participant = ? AND attempt = ? ORDER BY position",
                               (participant, attempt)).fetchall()

    def completed_count(self, participant: int, attempt: int, condition: str) -> int:
        return int(self.db.execute(
            "SELECT COUNT(*) FROM episodes WHERE participant = ? AND attempt = ? AND condition = ? "
            "AND status = 'completed'", (participant, attempt, condition)).fetchone()[0])

    def max_episodes(self, participant: int, attempt: int) -> int | None:
        """The episodes per condition of the attempt's latest session (``--max-episodes`` or the protocol's)."""
        row = self.db.execute("SELECT max_episodes FROM sessions WHERE participant = ? AND attempt = ? "
                              "ORDER BY id DESC LIMIT 1", (participant, attempt)).fetchone()
        return None if row is None else int(row[0])

    def questionnaire_count(self, participant: int, attempt: int) -> int:
        return int(self.db.execute("SELECT COUNT(*) FROM questionnaires WHERE participant = ? AND attempt = ?",
                                   (participant, attempt)).fetchone()[0])

    def episode_timings(self, participant: int, attempt: int) -> list[dict[str, Any]]:
        """The step-timing records of a participant's completed, non-practice episodes."""
        rows = self.db.execute("SELECT timing FROM episodes WHERE participant = ? AND attempt = ? "
                               "AND status = 'completed' AND practice = 0", (participant, attempt))
        return [json.loads(r[0]) for r in rows if r[0]]

    def completed_episodes_of(self, participants: Sequence[int]) -> int:
        """How many episodes these participants have completed (every attempt)."""
        if not participants:
            return 0
        marks = ",".join("?" * len(participants))
        return int(self.db.execute(f"SELECT COUNT(*) FROM episodes WHERE status = 'completed' "
                                   f"AND participant IN ({marks})", list(participants)).fetchone()[0])

    def counts(self) -> dict[str, int]:
        """Rows per kind: participants, completed non-practice episodes, evaluations, steps."""
        one = lambda sql: int(self.db.execute(sql).fetchone()[0])  # noqa: E731
        return {"participants": one("SELECT COUNT(*) FROM participants"),
                "episodes": one("SELECT COUNT(*) FROM episodes WHERE status = 'completed' AND practice = 0"),
                "evaluations": one("SELECT COUNT(*) FROM evaluations"),
                "steps": one("SELECT COUNT(*) FROM steps")}


# ------------------------------------------------------------------ one participant's data, between stores
#
# A job that runs where this data directory cannot be reached (a Ray node) runs its participant on a
# store of its own, seeded with the participant's data from here, and gives back what that store then
# holds; the driver writes it here in one transaction. So this file keeps one writer, and the rows are
# the ones the session loop wrote (a resumed participant resumes on the copy exactly as it would here).

ID_TABLES = ("sessions", "episodes", "events")  # keyed by an autoincrement id, renumbered on import
ID_REFERENCES = {("episodes", "session_id"): "sessions", ("steps", "episode_id"): "episodes",
                 ("evaluations", "episode_id"): "episodes", ("events", "session_id"): "sessions"}
KEYED_TABLES = {"protocol_versions": ("hash",), "participants": ("participant",),
                "attempts": ("participant", "attempt"), "conditions": ("participant", "attempt", "condition"),
                "steps": ("episode_id", "t"), "evaluations": ("episode_id",),
                "questionnaires": ("participant", "attempt", "condition", "instrument")}
UPDATED_TABLES = ("attempts", "conditions")  # keyed rows the session loop updates; the others are never rewritten
TRANSFER_ORDER = ("protocol_versions", "participants", "attempts", "sessions", "conditions", "episodes", "steps",
                  "evaluations", "questionnaires", "events")
_SELECT_PARTICIPANT = {
    "protocol_versions": "SELECT * FROM protocol_versions ORDER BY first_used",
    "participants": "SELECT * FROM participants WHERE participant = ?",
    "attempts": "SELECT * FROM attempts WHERE participant = ? ORDER BY attempt",
    "sessions": "SELECT * FROM sessions WHERE participant = ? ORDER BY id",
    "conditions": "SELECT * FROM conditions WHERE participant = ?",
    "episodes": "SELECT * FROM episodes WHERE participant = ? ORDER BY id",
    "steps": "SELECT s.* FROM steps s JOIN episodes e ON e.id = s.episode_id WHERE e.participant = ? "
             "ORDER BY s.episode_id, s.t",
    "evaluations": "SELECT v.* FROM evaluations v JOIN episodes e ON e.id = v.episode_id WHERE e.participant = ?",
    "questionnaires": "SELECT * FROM questionnaires WHERE participant = ?",
    "events": "SELECT v.* FROM events v JOIN sessions s ON s.id = v.session_id WHERE s.participant = ? ORDER BY v.id",
}


@dataclass
class ParticipantData:
    """Every row and checkpoint file of one participant (and the protocol versions its sessions name).

    ``base_ids``: per id table, the ids the destination store already holds for this participant
    (those rows are updated on import, the others inserted under new ids).
    """

    participant: int
    columns: dict[str, list[str]]
    rows: dict[str, list[tuple]]
    files: dict[str, bytes]  # path relative to the data directory -> content
    base_ids: dict[str, list[int]]

    def count(self, table: str) -> int:
        return len(self.rows.get(table, ()))


def export_participant(store: Store, participant: int) -> ParticipantData:
    """Everything ``store`` holds of ``participant`` (call with the participant's lock held)."""
    store.flush_steps()
    columns, rows = {}, {}
    for table in TRANSFER_ORDER:
        params = () if table == "protocol_versions" else (participant,)
        cur = store.db.execute(_SELECT_PARTICIPANT[table], params)
        columns[table] = [d[0] for d in cur.description]
        rows[table] = [tuple(r) for r in cur.fetchall()]
    files = {}
    folder = store.data_dir / "checkpoints" / f"p{participant:03d}"
    for path in sorted(folder.rglob("*.pt")) if folder.exists() else []:
        files[str(path.relative_to(store.data_dir))] = path.read_bytes()
    ids = {t: [r[columns[t].index("id")] for r in rows[t]] for t in ID_TABLES}
    return ParticipantData(participant, columns, rows, files, ids)


def import_participant(store: Store, data: ParticipantData, *, keep_ids: bool = False) -> None:
    """Write ``data`` into ``store``: checkpoint files first (atomically), then every row in one transaction.

    ``keep_ids``: insert the rows under their own ids (a fresh store, as a job's working copy); otherwise
    rows whose id is in ``data.base_ids`` update the row of that id (the same participant's, as the
    session loop left it), the others are inserted under new ids with their references renumbered, and
    keyed rows are inserted or updated by their key. Checkpoint files of the participant that ``data``
    no longer has are removed afterwards (derived state: the store prunes them the same way).
    """
    for rel, content in data.files.items():
        _write_bytes_atomic(store.data_dir / rel, content)
    mapping: dict[str, dict[int, int]] = {t: {} for t in ID_TABLES}
    with store.transaction():
        for table in TRANSFER_ORDER:
            cols = data.columns[table]
            for row in data.rows[table]:
                values = dict(zip(cols, row, strict=True))
                for (tab, col), target in ID_REFERENCES.items():
                    if tab == table and values.get(col) is not None and not keep_ids:
                        values[col] = mapping[target].get(values[col], values[col])
                if table in ID_TABLES:
                    mapping[table][values["id"]] = _put_id_row(store.db, table, values, keep_ids,
                                                               values["id"] in set(data.base_ids.get(table, ())))
                else:
                    _put_keyed_row(store.db, table, values, KEYED_TABLES[table], table in UPDATED_TABLES)
    kept = {store.data_dir / rel for rel in data.files}
    folder = store.data_dir / "checkpoints" / f"p{data.participant:03d}"
    for path in folder.rglob("*.pt") if folder.exists() else []:
        if path not in kept:
            path.unlink(missing_ok=True)


def _put_id_row(db: sqlite3.Connection, table: str, values: dict[str, Any], keep_id: bool, existing: bool) -> int:
    if existing and not keep_id:
        cols = [c for c in values if c != "id"]
        db.execute(f"UPDATE {table} SET {', '.join(f'{c} = ?' for c in cols)} WHERE id = ?",
                   [values[c] for c in cols] + [values["id"]])
        return int(values["id"])
    cols = list(values) if keep_id else [c for c in values if c != "id"]
    cur = db.execute(f"INSERT INTO {table} ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})",
                     [values[c] for c in cols])
    return int(values["id"]) if keep_id else int(cur.lastrowid)


def _put_keyed_row(db: sqlite3.Connection, table: str, values: dict[str, Any], key: tuple[str, ...],
                   updated: bool) -> None:
    cols = list(values)
    rest = [c for c in cols if c not in key]
    update = f"DO UPDATE SET {', '.join(f'{c} = excluded.{c}' for c in rest)}" if rest and updated else "DO NOTHING"
    db.execute(f"INSERT INTO {table} ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))}) "
               f"ON CONFLICT ({', '.join(key)}) {update}", [values[c] for c in cols])


def _write_bytes_atomic(path: Path, content: bytes) -> None:
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            f.write(content)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise StoreError(f"cannot write the checkpoint {path}: {exc.strerror or exc}; free some space (or fix "
                         "the directory) and run the same command again") from None
