"""The study's SQLite store: one file per study, written by this module alone.

Layout of a data directory::

    study.db                       the truth (WAL journal)
    checkpoints/p007/reacher/a1/   agent (+ simulated participant) state after the last finished episode
    locks/p007-reacher.lock        held while the set (participant 7, Reacher) is being run

The unit of data is the set (participant, task): a participant may do several tasks, each a set
with its own assignment (order, seed), attempts, sessions, conditions and questionnaires.

Guarantees:

- Steps are flushed at least every ``flush_seconds`` (1 s) during an episode, so a crash loses
  at most about a second of steps; they stay in the database, marked with their episode.
- A finished episode is committed in one transaction with its evaluation and never rewritten.
- An episode that was running when the process died is marked ``interrupted`` (kept, never
  deleted); the episode is then run again from its start under a new row.
- The checkpoint after episode k is written atomically (temp file + rename) *before* episode k
  is committed: it is written and synced in the background (while the runner evaluates the policy)
  and the episode's commit waits for it; resuming loads the checkpoint of the last committed episode. The participant's
  go-on decision after episode k is stored in one transaction with their state after making it
  (`decisions`, the latest per condition), so a resume continues with the participant as they were
  after deciding. Older checkpoints of a condition are removed once a newer episode is committed
  (they are derived state: the stored steps and evaluations are the data).
- A session whose process died stays ``running`` until the set is run again; it is then
  marked ``interrupted``.
- ``--redo`` starts a new attempt of a set; earlier attempts stay in the store.
- The protocol's text and hash are stored; a changed protocol is refused unless allowed, and
  then stored as a new version beside the old.
- Imports (``study import``) write in one transaction: everything or nothing. They record where the
  data came from (`imports`), every source file with its sha256 and whether it was imported or
  skipped and why (`import_files`), the runs each condition came from (`runs`), every questionnaire
  submission and how it was matched to a set (`tlx_submissions`), baselines trained by the original
  study (`imported_baselines`) and series outside the design (`imported_series`).

Schema versions: 1 keyed everything by participant (one task each); 2 keys by (participant, task)
and adds the import tables; 3 adds `decisions` (version 2 kept the decision's state in a
``*.decision.pt`` file beside the checkpoint, still read on resume). `Store` upgrades an older file
in place, in one transaction; `StoreReader` never writes, and reads an older file through an upgraded
copy in memory.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import pickle
import socket
import sqlite3
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from study import faults
from study.state_format import load_state, serialise_state

SCHEMA_VERSION = 3
DB_NAME = "study.db"
PRACTICE = "__practice__"
RECORDING = "recording"  # status of an imported run's steps that cannot be told apart by episode (episode -1)

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS protocol_versions (
    hash TEXT PRIMARY KEY, name TEXT NOT NULL, text TEXT NOT NULL, canonical TEXT NOT NULL,
    first_used TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS participants (
    participant INTEGER NOT NULL, task TEXT NOT NULL, sequence_index INTEGER NOT NULL,
    conditions TEXT NOT NULL, seed INTEGER NOT NULL, created TEXT NOT NULL,
    PRIMARY KEY (participant, task));
CREATE TABLE IF NOT EXISTS attempts (
    participant INTEGER NOT NULL, task TEXT NOT NULL, attempt INTEGER NOT NULL,
    simulated INTEGER NOT NULL, status TEXT NOT NULL, started TEXT NOT NULL, ended TEXT,
    checkpoints TEXT NOT NULL,
    PRIMARY KEY (participant, task, attempt),
    FOREIGN KEY (participant, task) REFERENCES participants(participant, task));
CREATE TABLE IF NOT EXISTS sessions (
    id INTEGER PRIMARY KEY AUTOINCREMENT, participant INTEGER NOT NULL, task TEXT NOT NULL,
    attempt INTEGER NOT NULL,
    protocol_hash TEXT NOT NULL REFERENCES protocol_versions(hash), code_version TEXT NOT NULL,
    git_commit TEXT, host TEXT NOT NULL, pid INTEGER NOT NULL, simulated INTEGER NOT NULL,
    max_episodes INTEGER NOT NULL, started TEXT NOT NULL, ended TEXT, status TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS conditions (
    participant INTEGER NOT NULL, task TEXT NOT NULL, attempt INTEGER NOT NULL, condition TEXT NOT NULL,
    position INTEGER NOT NULL, method TEXT NOT NULL, space TEXT NOT NULL, status TEXT NOT NULL,
    stop_reason TEXT, started TEXT, ended TEXT,
    PRIMARY KEY (participant, task, attempt, condition));
CREATE TABLE IF NOT EXISTS episodes (
    id INTEGER PRIMARY KEY AUTOINCREMENT, participant INTEGER NOT NULL, task TEXT NOT NULL,
    attempt INTEGER NOT NULL, condition TEXT NOT NULL, episode INTEGER NOT NULL, practice INTEGER NOT NULL,
    seed INTEGER NOT NULL, status TEXT NOT NULL, session_id INTEGER NOT NULL REFERENCES sessions(id),
    return REAL, length INTEGER, feedback_steps INTEGER, feedback_rate REAL, terminated INTEGER,
    participant_stopped INTEGER, timing TEXT, started TEXT NOT NULL, ended TEXT);
CREATE UNIQUE INDEX IF NOT EXISTS one_completed_episode ON episodes
    (participant, task, attempt, condition, episode) WHERE status = 'completed';
CREATE TABLE IF NOT EXISTS steps (
    episode_id INTEGER NOT NULL REFERENCES episodes(id), t INTEGER NOT NULL,
    obs BLOB NOT NULL, action BLOB NOT NULL, feedback BLOB, reward REAL,
    demonstrated INTEGER NOT NULL, terminated INTEGER NOT NULL, truncated INTEGER NOT NULL,
    wall_time REAL NOT NULL, PRIMARY KEY (episode_id, t)) WITHOUT ROWID;
CREATE TABLE IF NOT EXISTS decisions (
    participant INTEGER NOT NULL, task TEXT NOT NULL, attempt INTEGER NOT NULL, condition TEXT NOT NULL,
    episode INTEGER NOT NULL, state BLOB NOT NULL,
    PRIMARY KEY (participant, task, attempt, condition));
CREATE TABLE IF NOT EXISTS evaluations (
    episode_id INTEGER PRIMARY KEY REFERENCES episodes(id), mean_return REAL NOT NULL,
    returns TEXT NOT NULL, seeds TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS questionnaires (
    participant INTEGER NOT NULL, task TEXT NOT NULL, attempt INTEGER NOT NULL, condition TEXT NOT NULL,
    instrument TEXT NOT NULL, scale TEXT NOT NULL, answers TEXT NOT NULL, submitted TEXT NOT NULL,
    PRIMARY KEY (participant, task, attempt, condition, instrument));
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY AUTOINCREMENT, session_id INTEGER, time TEXT NOT NULL,
    kind TEXT NOT NULL, detail TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS imports (
    id INTEGER PRIMARY KEY AUTOINCREMENT, format TEXT NOT NULL, source TEXT NOT NULL,
    source_git_commit TEXT, files_sha256 TEXT NOT NULL, importer_version TEXT NOT NULL,
    code_git_commit TEXT, options TEXT NOT NULL, summary TEXT NOT NULL, imported TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS import_files (
    import_id INTEGER NOT NULL REFERENCES imports(id), path TEXT NOT NULL, sha256 TEXT NOT NULL,
    bytes INTEGER NOT NULL, status TEXT NOT NULL, kind TEXT NOT NULL, reason TEXT NOT NULL,
    PRIMARY KEY (import_id, path));
CREATE TABLE IF NOT EXISTS runs (
    import_id INTEGER NOT NULL REFERENCES imports(id), participant INTEGER NOT NULL, task TEXT NOT NULL,
    attempt INTEGER NOT NULL, condition TEXT NOT NULL, method TEXT NOT NULL, source TEXT NOT NULL,
    role TEXT NOT NULL, started TEXT NOT NULL, episodes INTEGER NOT NULL, note TEXT NOT NULL,
    PRIMARY KEY (participant, task, attempt, condition));
CREATE TABLE IF NOT EXISTS tlx_submissions (
    import_id INTEGER NOT NULL REFERENCES imports(id), row INTEGER NOT NULL, submitted TEXT NOT NULL,
    stamp TEXT NOT NULL, task TEXT NOT NULL, answers TEXT NOT NULL, duplicate_of INTEGER,
    status TEXT NOT NULL, participant INTEGER, attempt INTEGER, gap_minutes REAL, candidates TEXT NOT NULL,
    PRIMARY KEY (import_id, row));
CREATE TABLE IF NOT EXISTS imported_baselines (
    import_id INTEGER NOT NULL REFERENCES imports(id), participant INTEGER NOT NULL, task TEXT NOT NULL,
    attempt INTEGER NOT NULL, method TEXT NOT NULL, space TEXT NOT NULL, iteration INTEGER NOT NULL,
    mean_return REAL NOT NULL, returns TEXT NOT NULL, source TEXT NOT NULL,
    PRIMARY KEY (participant, task, attempt, method, space, source, iteration));
CREATE TABLE IF NOT EXISTS imported_series (
    import_id INTEGER NOT NULL REFERENCES imports(id), name TEXT NOT NULL, row INTEGER NOT NULL,
    source TEXT NOT NULL, values_json TEXT NOT NULL, PRIMARY KEY (import_id, name, row));
"""

# Version 1 -> 2: the task joins the key of every per-participant table (version 1 had one task per
# participant, read from its participants row); attempts name their checkpoint directory (version 1's
# layout: checkpoints/p007/a1); episodes may carry a feedback rate without steps (imported runs). The
# steps table is kept as it is (rebuilding it would copy every step): an upgraded file keeps steps.reward
# NOT NULL, which only imports (always into a new store) need to leave empty.
_TASK_OF = "(SELECT p.task FROM participants p WHERE p.participant = {t}.participant)"
_MIGRATE_1_TO_2 = {
    "participants": "SELECT participant, task, sequence_index, conditions, seed, created FROM participants",
    "attempts": f"SELECT participant, {_TASK_OF.format(t='attempts')}, attempt, simulated, status, started, ended, "
                "printf('checkpoints/p%03d/a%d', participant, attempt) FROM attempts",
    "sessions": f"SELECT id, participant, {_TASK_OF.format(t='sessions')}, attempt, protocol_hash, code_version, "
                "git_commit, host, pid, simulated, max_episodes, started, ended, status FROM sessions",
    "conditions": f"SELECT participant, {_TASK_OF.format(t='conditions')}, attempt, condition, position, method, "
                  "space, status, stop_reason, started, ended FROM conditions",
    "episodes": f"SELECT id, participant, {_TASK_OF.format(t='episodes')}, attempt, condition, episode, practice, "
                "seed, status, session_id, return, length, feedback_steps, NULL, terminated, participant_stopped, "
                "timing, started, ended FROM episodes",
    "questionnaires": f"SELECT participant, {_TASK_OF.format(t='questionnaires')}, attempt, condition, "
                      "instrument, scale, answers, submitted FROM questionnaires",
}


class StoreError(Exception):
    """A refusal of the store: a clear sentence for the person at the terminal."""


def now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def to_blob(x: Any, dtype: type = np.float32) -> bytes:
    return np.asarray(x, dtype=dtype).tobytes()


@dataclass(frozen=True)
class EpisodeKey:
    participant: int
    task: str
    attempt: int
    condition: str
    episode: int


class ParticipantLock:
    """An exclusive lock on one set across processes (released by the OS on any death)."""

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


RESUMES_FROM_LAST = ": it resumes from the last finished episode"


def _statements(schema: str = SCHEMA) -> list[str]:
    return [s.strip() for s in schema.split(";") if s.strip()]


def _table_definitions() -> dict[str, str]:
    """CREATE TABLE statement per table of the current schema."""
    out = {}
    for statement in _statements():
        if statement.startswith("CREATE TABLE"):
            out[statement.split()[5]] = statement
    return out


def _schema_version(db: sqlite3.Connection) -> int | None:
    try:
        row = db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
    except sqlite3.OperationalError:  # no meta table: a new, empty file
        return None
    return None if row is None else int(row[0])


def _migrate(db: sqlite3.Connection, version: int) -> None:
    """Upgrade the schema from ``version`` to `SCHEMA_VERSION` inside the caller's transaction."""
    if version == 1:
        definitions = _table_definitions()
        for table, select in _MIGRATE_1_TO_2.items():
            db.execute(definitions[table].replace(f"IF NOT EXISTS {table} (", f"{table}__v2 (", 1))
            db.execute(f"INSERT INTO {table}__v2 {select}")
        db.execute("DROP INDEX IF EXISTS one_completed_episode")
        for table in _MIGRATE_1_TO_2:
            db.execute(f"DROP TABLE {table}")
        for table in _MIGRATE_1_TO_2:
            db.execute(f"ALTER TABLE {table}__v2 RENAME TO {table}")
        version = 2
    for statement in _statements():
        db.execute(statement)
    db.execute("UPDATE meta SET value = ? WHERE key = 'schema_version'", (str(SCHEMA_VERSION),))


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
        self.upgraded_from: int | None = None
        try:
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=NORMAL")
            version = _schema_version(self.db)
            if version is not None and version > SCHEMA_VERSION:
                raise StoreError(f"{self.path}: schema version {version}, this code reads versions up to "
                                 f"{SCHEMA_VERSION}; use a newer version of the platform")
            if version is not None and version < SCHEMA_VERSION:
                self._upgrade(version)
            with self.transaction():
                for statement in _statements():
                    self.db.execute(statement)
                self.db.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            self.db.execute("PRAGMA foreign_keys=ON")
        except StoreError:
            raise
        except sqlite3.DatabaseError as exc:
            if isinstance(exc, sqlite3.OperationalError) and "full" in str(exc):
                raise self._write_error(exc) from None
            raise StoreError(f"{self.path} is not a readable study database: {exc}") from None
        self._pending_steps: list[tuple] = []
        self._last_flush = time.perf_counter()
        # checkpoint folders by set attempt, those cleaned of stale files by this process, and per
        # (folder, condition) the first episode whose files may still exist (pruned below it)
        self._checkpoint_dirs: dict[tuple[int, str, int], Path] = {}
        self._cleaned: set[Path] = set()
        self._pruned: dict[tuple[Path, str], int] = {}
        # checkpoint writes and prunes run one after another on a thread of their own (see `_in_background`)
        self._file_writer: ThreadPoolExecutor | None = None
        self._file_jobs: list[Future[None]] = []

    def _upgrade(self, version: int) -> None:
        """Migrate an older file in place: one transaction, foreign keys checked before it commits."""
        self.db.execute("PRAGMA foreign_keys=OFF")  # tables are rebuilt; checked below
        with self.transaction():
            _migrate(self.db, version)
            broken = self.db.execute("PRAGMA foreign_key_check").fetchall()
            if broken:
                raise StoreError(f"{self.path}: cannot upgrade schema version {version} to {SCHEMA_VERSION}: "
                                 f"{len(broken)} rows refer to missing rows (first: table {broken[0][0]}); "
                                 "the file is left as it was")
        self.upgraded_from = version

    # ------------------------------------------------------------------ plumbing

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """One atomic write: everything inside commits together or not at all.

        Nested use joins the outer transaction (an import stages every row, then commits once). A write
        the disk refuses (full, read-only, gone) is a `StoreError` that names the file; what was
        committed before stays, and the same command resumes once the disk is fixed.
        """
        if self.db.in_transaction:
            yield self.db
            return
        # BEGIN inside the try: a Ctrl-C or SIGTERM (KeyboardInterrupt) that lands just after it must
        # roll back too, or the interrupted run's last writes (its session marked interrupted) would
        # join that open transaction as nested ones and never commit
        try:
            self.db.execute("BEGIN IMMEDIATE")
            yield self.db
            self.db.execute("COMMIT")
        except BaseException as exc:
            if self.db.in_transaction:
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
        """Flush the queued steps and wait for the file work (a failed checkpoint write does not keep the
        steps from being written), then close."""
        try:
            self.flush_steps()
        finally:
            try:
                self.wait_for_files()
            finally:
                if self._file_writer is not None:
                    self._file_writer.shutdown(wait=True)
                    self._file_writer = None
                self.db.close()

    def _in_background(self, work: Callable[[], None]) -> None:
        """Run ``work`` on the store's file thread, after the file work submitted before it (FIFO); its
        error is raised by the next `wait_for_files`. The thread starts with the first checkpoint and
        ends with `close`, so a store that never checkpoints (as a process pool's parent) has none."""
        if self._file_writer is None:
            self._file_writer = ThreadPoolExecutor(max_workers=1, thread_name_prefix="store-files")
        self._file_jobs.append(self._file_writer.submit(work))

    def wait_for_files(self) -> None:
        """Wait until every checkpoint written and pruned so far is on disk; raise the first failure."""
        jobs, self._file_jobs = self._file_jobs, []
        errors = [error for error in (job.exception() for job in jobs) if error is not None]
        if errors:
            raise errors[0]

    def lock_participant(self, participant: int, task: str) -> ParticipantLock:
        return ParticipantLock(self.data_dir / "locks" / f"p{participant:03d}-{task}.lock")

    # ------------------------------------------------------------------ protocol

    def protocol_versions(self) -> list[sqlite3.Row]:
        return self.db.execute("SELECT * FROM protocol_versions ORDER BY first_used").fetchall()

    def record_protocol(self, name: str, digest: str, text: str, canonical: dict) -> None:
        with self.transaction():
            self.db.execute("INSERT OR IGNORE INTO protocol_versions VALUES (?, ?, ?, ?, ?)",
                            (digest, name, text, json.dumps(canonical, sort_keys=True), now()))

    def has_data(self) -> bool:
        return self.db.execute("SELECT 1 FROM episodes LIMIT 1").fetchone() is not None

    # ------------------------------------------------------------------ sets and attempts

    def ensure_participant(self, participant: int, task: str, sequence_index: int,
                           conditions: Sequence[str], seed: int) -> None:
        """Record the set's assignment; refuse if it differs from the stored one."""
        row = self.db.execute("SELECT * FROM participants WHERE participant = ? AND task = ?",
                              (participant, task)).fetchone()
        stored = (sequence_index, json.dumps(list(conditions)), seed)
        if row is None:
            with self.transaction():
                self.db.execute("INSERT INTO participants VALUES (?, ?, ?, ?, ?, ?)",
                                (participant, task, *stored, now()))
        elif (row["sequence_index"], row["conditions"], row["seed"]) != stored:
            raise StoreError(
                f"participant {participant} ({task}) was assigned order "
                f"{' -> '.join(json.loads(row['conditions']))}, seed {row['seed']}; the protocol now gives "
                f"{' -> '.join(conditions)}, seed {seed}. Refusing to mix them.")

    def latest_attempt(self, participant: int, task: str) -> sqlite3.Row | None:
        return self.db.execute("SELECT * FROM attempts WHERE participant = ? AND task = ? "
                               "ORDER BY attempt DESC LIMIT 1", (participant, task)).fetchone()

    def new_attempt(self, participant: int, task: str, simulated: bool, started: str | None = None,
                    status: str = "running") -> int:
        with self.transaction():
            row = self.db.execute("SELECT COALESCE(MAX(attempt), 0) FROM attempts WHERE participant = ? "
                                  "AND task = ?", (participant, task)).fetchone()
            attempt = int(row[0]) + 1
            checkpoints = f"checkpoints/p{participant:03d}/{task}/a{attempt}"
            self.db.execute("INSERT INTO attempts VALUES (?, ?, ?, ?, ?, ?, NULL, ?)",
                            (participant, task, attempt, int(simulated), status, started or now(), checkpoints))
        return attempt

    def finish_attempt(self, participant: int, task: str, attempt: int, ended: str | None = None) -> None:
        with self.transaction():
            self.db.execute("UPDATE attempts SET status = 'completed', ended = ? "
                            "WHERE participant = ? AND task = ? AND attempt = ?",
                            (ended or now(), participant, task, attempt))

    # ------------------------------------------------------------------ sessions and events

    def begin_session(self, participant: int, task: str, attempt: int, protocol_hash: str, code_version: str,
                      git_commit: str | None, simulated: bool, max_episodes: int, started: str | None = None,
                      status: str = "running") -> int:
        with self.transaction():
            cur = self.db.execute(
                "INSERT INTO sessions (participant, task, attempt, protocol_hash, code_version, git_commit, host, "
                "pid, simulated, max_episodes, started, status) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (participant, task, attempt, protocol_hash, code_version, git_commit, socket.gethostname(),
                 os.getpid(), int(simulated), max_episodes, started or now(), status))
        return int(cur.lastrowid)

    def close_stale_sessions(self, participant: int, task: str) -> int:
        """Sessions of the set still marked running (their process died): mark them interrupted, ended at
        the last time they wrote an episode. Call with the set's lock held."""
        with self.transaction():
            cur = self.db.execute(
                "UPDATE sessions SET status = 'interrupted', ended = (SELECT MAX(COALESCE(e.ended, e.started)) "
                "FROM episodes e WHERE e.session_id = sessions.id) WHERE participant = ? AND task = ? "
                "AND status = 'running'", (participant, task))
        return cur.rowcount

    def end_session(self, session_id: int, status: str, ended: str | None = None) -> None:
        self.flush_steps()
        with self.transaction():
            self.db.execute("UPDATE sessions SET ended = ?, status = ? WHERE id = ?",
                            (ended or now(), status, session_id))

    def protocol_hashes_used(self) -> set[str]:
        return {r[0] for r in self.db.execute("SELECT DISTINCT protocol_hash FROM sessions")}

    def log_event(self, session_id: int | None, kind: str, **detail: Any) -> None:
        with self.transaction():
            self.db.execute("INSERT INTO events (session_id, time, kind, detail) VALUES (?, ?, ?, ?)",
                            (session_id, now(), kind, json.dumps(detail, default=str)))

    # ------------------------------------------------------------------ conditions

    def condition_row(self, participant: int, task: str, attempt: int, condition: str) -> sqlite3.Row | None:
        return self.db.execute("SELECT * FROM conditions WHERE participant = ? AND task = ? AND attempt = ? "
                               "AND condition = ?", (participant, task, attempt, condition)).fetchone()

    def begin_condition(self, participant: int, task: str, attempt: int, condition: str, position: int,
                        method: str, space: str, started: str | None = None) -> None:
        with self.transaction():
            self.db.execute(
                "INSERT OR IGNORE INTO conditions VALUES (?, ?, ?, ?, ?, ?, ?, 'running', NULL, ?, NULL)",
                (participant, task, attempt, condition, position, method, space, started or now()))

    def set_stop_reason(self, participant: int, task: str, attempt: int, condition: str, stop_reason: str) -> None:
        """Record at once that the participant ended the condition (the questionnaire may follow)."""
        with self.transaction():
            self.db.execute("UPDATE conditions SET stop_reason = ? WHERE participant = ? AND task = ? "
                            "AND attempt = ? AND condition = ?", (stop_reason, participant, task, attempt, condition))

    def finish_condition(self, participant: int, task: str, attempt: int, condition: str, stop_reason: str,
                         ended: str | None = None) -> None:
        with self.transaction():
            self.db.execute("UPDATE conditions SET status = 'completed', stop_reason = ?, ended = ? "
                            "WHERE participant = ? AND task = ? AND attempt = ? AND condition = ?",
                            (stop_reason, ended or now(), participant, task, attempt, condition))

    # ------------------------------------------------------------------ episodes and steps

    def completed_episodes(self, participant: int, task: str, attempt: int, condition: str) -> list[sqlite3.Row]:
        return self.db.execute(
            "SELECT * FROM episodes WHERE participant = ? AND task = ? AND attempt = ? AND condition = ? "
            "AND status = 'completed' ORDER BY episode", (participant, task, attempt, condition)).fetchall()

    def begin_episode(self, key: EpisodeKey, seed: int, practice: bool, session_id: int,
                      started: str | None = None) -> int:
        """A new episode row; any earlier unfinished row of the same episode becomes 'interrupted'."""
        with self.transaction():
            self.db.execute(
                "UPDATE episodes SET status = 'interrupted' WHERE participant = ? AND task = ? AND attempt = ? "
                "AND condition = ? AND episode = ? AND status = 'running'",
                (key.participant, key.task, key.attempt, key.condition, key.episode))
            cur = self.db.execute(
                "INSERT INTO episodes (participant, task, attempt, condition, episode, practice, seed, status, "
                "session_id, started) VALUES (?, ?, ?, ?, ?, ?, ?, 'running', ?, ?)",
                (key.participant, key.task, key.attempt, key.condition, key.episode, int(practice), seed,
                 session_id, started or now()))
        return int(cur.lastrowid)

    def episode(self, episode_id: int) -> sqlite3.Row:
        return self.db.execute("SELECT * FROM episodes WHERE id = ?", (episode_id,)).fetchone()

    def record_decision(self, episode_id: int, stopped: bool, participant_state: dict[str, Any] | None = None
                        ) -> None:
        """Whether the participant stopped after this (completed) episode; with ``participant_state``
        (their state after deciding), both in one transaction, the state replacing the condition's last."""
        # plain pickle: a participant's state holds no tensors, and torch.save's per-object hook costs
        # ten times as much for it (0.3 ms of a simulated teacher's 3 KB)
        blob = None if participant_state is None else pickle.dumps(
            {"go_on": not stopped, "participant": participant_state}, protocol=5)
        with self.transaction():
            self.db.execute("UPDATE episodes SET participant_stopped = ? WHERE id = ?", (int(stopped), episode_id))
            if blob is not None:
                self.db.execute(
                    "INSERT OR REPLACE INTO decisions SELECT participant, task, attempt, condition, episode, ? "
                    "FROM episodes WHERE id = ?", (blob, episode_id))

    def evaluation_mean(self, episode_id: int) -> float | None:
        """The mean return of the policy evaluation after an episode (None when there was none)."""
        row = self.db.execute("SELECT mean_return FROM evaluations WHERE episode_id = ?", (episode_id,)).fetchone()
        return None if row is None else float(row[0])

    def evaluation_means(self, participant: int, task: str, attempt: int, condition: str) -> list[float]:
        """The policy evaluations of a condition's completed episodes, in episode order."""
        rows = self.db.execute(
            "SELECT v.mean_return FROM evaluations v JOIN episodes e ON e.id = v.episode_id WHERE e.participant = ? "
            "AND e.task = ? AND e.attempt = ? AND e.condition = ? ORDER BY e.episode",
            (participant, task, attempt, condition))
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
        """Commit the episode, its remaining steps and its evaluation in one transaction, once the
        checkpoints saved before are on disk."""
        self.wait_for_files()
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

    def questionnaire(self, participant: int, task: str, attempt: int, condition: str,
                      instrument: str) -> sqlite3.Row | None:
        return self.db.execute(
            "SELECT * FROM questionnaires WHERE participant = ? AND task = ? AND attempt = ? AND condition = ? "
            "AND instrument = ?", (participant, task, attempt, condition, instrument)).fetchone()

    def save_questionnaire(self, participant: int, task: str, attempt: int, condition: str, instrument: str,
                           scale: str, answers: dict[str, Any], submitted: str | None = None) -> None:
        """Store the raw answers; a second submission for the same condition is refused."""
        try:
            with self.transaction():
                self.db.execute("INSERT INTO questionnaires VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                                (participant, task, attempt, condition, instrument, scale,
                                 json.dumps(answers, sort_keys=True), submitted or now()))
        except sqlite3.IntegrityError:
            raise StoreError(f"participant {participant} ({task}) already answered {instrument} for {condition}; "
                             "answers are never overwritten") from None

    # ------------------------------------------------------------------ checkpoints

    def checkpoint_dir(self, participant: int, task: str, attempt: int) -> Path:
        known = self._checkpoint_dirs.get((participant, task, attempt))
        if known is not None:
            return known
        row = self.db.execute("SELECT checkpoints FROM attempts WHERE participant = ? AND task = ? AND attempt = ?",
                              (participant, task, attempt)).fetchone()
        if row is None:
            return self.data_dir / f"checkpoints/p{participant:03d}/{task}/a{attempt}"
        # an attempt's folder is fixed when its row is made (opening an older store renames it first)
        folder = self._checkpoint_dirs[(participant, task, attempt)] = self.data_dir / row[0]
        return folder

    def checkpoint_path(self, participant: int, task: str, attempt: int, condition: str, episode: int) -> Path:
        return self.checkpoint_dir(participant, task, attempt) / f"{condition}.ep{episode:03d}.pt"

    def save_checkpoint(self, participant: int, task: str, attempt: int, condition: str, episode: int,
                        state: dict[str, Any]) -> Path:
        """Write the state after ``episode`` atomically (a reader sees the old file or the new one): the
        state is serialised now and written and synced in the background; `wait_for_files` (and
        `finish_episode`, `load_checkpoint`, `close`) wait for it."""
        if self.checkpoint_dir(participant, task, attempt) not in self._cleaned:
            self.remove_stale_checkpoints(participant, task, attempt)
        path = self.checkpoint_path(participant, task, attempt, condition, episode)
        content = serialise_state(state)
        self._in_background(lambda: _write_bytes_atomic(path, content, RESUMES_FROM_LAST))
        return path

    def remove_stale_checkpoints(self, participant: int, task: str, attempt: int) -> None:
        """Remove half-written checkpoints (``*.tmp<pid>``) of a run that died while writing one.

        Only the process that holds the set's lock writes its checkpoints, so any such file in its
        directory is left over (and once this process has removed them, none is left until it dies).
        """
        self.wait_for_files()  # this process's own temporary file may be being written
        folder = self.checkpoint_dir(participant, task, attempt)
        self._cleaned.add(folder)
        for stale in folder.glob("*.tmp*"):
            stale.unlink(missing_ok=True)

    def load_checkpoint(self, participant: int, task: str, attempt: int, condition: str,
                        episode: int) -> dict[str, Any]:
        self.wait_for_files()
        path = self.checkpoint_path(participant, task, attempt, condition, episode)
        if not path.exists():
            raise StoreError(f"cannot resume: the checkpoint {path} after episode {episode + 1} is missing")
        try:
            return load_state(path)
        except Exception as exc:  # a damaged file: pickle and torch raise many kinds
            raise StoreError(
                f"cannot resume: the checkpoint {path} after episode {episode + 1} cannot be read "
                f"({type(exc).__name__}: {exc}); the stored episodes are kept: run the set again as a new "
                "attempt (study run --participant N --task TASK --redo), or restore the file from a backup"
            ) from None

    def legacy_decision_path(self, participant: int, task: str, attempt: int, condition: str, episode: int
                             ) -> Path:
        """Where schema version 2 kept the decision after ``episode`` and the participant's state."""
        return self.checkpoint_dir(participant, task, attempt) / f"{condition}.ep{episode:03d}.decision.pt"

    def load_decision(self, participant: int, task: str, attempt: int, condition: str,
                      episode: int) -> dict[str, Any] | None:
        """The go-on decision after ``episode`` with the participant's state after it (``go_on``,
        ``participant``), when it was stored: from the database, or a version-2 store's file."""
        row = self.db.execute("SELECT state FROM decisions WHERE participant = ? AND task = ? AND attempt = ? "
                              "AND condition = ? AND episode = ?",
                              (participant, task, attempt, condition, episode)).fetchone()
        if row is not None:
            return pickle.loads(row[0])
        path = self.legacy_decision_path(participant, task, attempt, condition, episode)
        return load_state(path) if path.exists() else None

    def prune_checkpoints(self, participant: int, task: str, attempt: int, condition: str,
                          keep_episode: int) -> None:
        """Remove this condition's checkpoints older than ``keep_episode`` (derived state).

        The first prune of a condition in this process looks at every file of the condition (a run
        that died may have left older ones, a version-2 store its decision files); later ones remove
        the checkpoints of the episodes in between.
        """
        folder = self.checkpoint_dir(participant, task, attempt)
        since = self._pruned.get((folder, condition))
        if since is None:
            paths = [path for path in folder.glob(f"{condition}.ep*.pt")
                     if int(path.name.rsplit(".ep", 1)[1][:3]) < keep_episode]
        else:
            paths = [self.checkpoint_path(participant, task, attempt, condition, k)
                     for k in range(since, keep_episode)]
        self._in_background(lambda: [path.unlink(missing_ok=True) for path in paths])
        self._pruned[(folder, condition)] = max(keep_episode, since or 0)

    # ------------------------------------------------------------------ imports
    #
    # An import calls these inside one `transaction()`: nothing is visible until all of it commits.

    def imports(self) -> list[sqlite3.Row]:
        return self.db.execute("SELECT * FROM imports ORDER BY id").fetchall()

    def import_files(self, import_id: int) -> list[sqlite3.Row]:
        return self.db.execute("SELECT * FROM import_files WHERE import_id = ? ORDER BY path",
                               (import_id,)).fetchall()

    def record_import(self, *, format: str, source: str, source_git_commit: str | None, files_sha256: str,
                      importer_version: str, code_git_commit: str | None, options: dict[str, Any],
                      summary: dict[str, Any]) -> int:
        with self.transaction():
            cur = self.db.execute(
                "INSERT INTO imports (format, source, source_git_commit, files_sha256, importer_version, "
                "code_git_commit, options, summary, imported) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (format, source, source_git_commit, files_sha256, importer_version, code_git_commit,
                 json.dumps(options, sort_keys=True), json.dumps(summary, sort_keys=True), now()))
        return int(cur.lastrowid)

    def add_import_file(self, import_id: int, path: str, sha256: str, size: int, status: str, kind: str,
                        reason: str) -> None:
        with self.transaction():
            self.db.execute("INSERT INTO import_files VALUES (?, ?, ?, ?, ?, ?, ?)",
                            (import_id, path, sha256, size, status, kind, reason))

    def add_imported_condition(self, participant: int, task: str, attempt: int, condition: str, position: int,
                               method: str, space: str, stop_reason: str, started: str, ended: str | None) -> None:
        with self.transaction():
            self.db.execute("INSERT INTO conditions VALUES (?, ?, ?, ?, ?, ?, ?, 'completed', ?, ?, ?)",
                            (participant, task, attempt, condition, position, method, space, stop_reason,
                             started, ended))

    def add_run(self, import_id: int, participant: int, task: str, attempt: int, condition: str, method: str,
                source: str, role: str, started: str, episodes: int, note: str) -> None:
        with self.transaction():
            self.db.execute("INSERT INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                            (import_id, participant, task, attempt, condition, method, source, role, started,
                             episodes, note))

    def add_imported_episode(self, key: EpisodeKey, session_id: int, *, status: str, started: str,
                             episode_return: float | None, length: int | None, feedback_steps: int | None,
                             feedback_rate: float | None, terminated: bool | None,
                             participant_stopped: bool | None,
                             evaluation: tuple[float, Sequence[float]] | None = None) -> int:
        """An episode as the source recorded it (any field may be unknown), with its evaluation
        (mean, the rollouts' returns when known) and no environment seed (-1: not recorded)."""
        with self.transaction():
            cur = self.db.execute(
                "INSERT INTO episodes (participant, task, attempt, condition, episode, practice, seed, status, "
                "session_id, return, length, feedback_steps, feedback_rate, terminated, participant_stopped, "
                "timing, started, ended) VALUES (?, ?, ?, ?, ?, 0, -1, ?, ?, ?, ?, ?, ?, ?, ?, '{}', ?, NULL)",
                (key.participant, key.task, key.attempt, key.condition, key.episode, status, session_id,
                 episode_return, length, feedback_steps, feedback_rate,
                 None if terminated is None else int(terminated),
                 None if participant_stopped is None else int(participant_stopped), started))
            episode_id = int(cur.lastrowid)
            if evaluation is not None:
                mean, returns = evaluation
                self.db.execute("INSERT INTO evaluations VALUES (?, ?, ?, '[]')",
                                (episode_id, float(mean), json.dumps([float(r) for r in returns])))
        return episode_id

    def add_imported_steps(self, episode_id: int, obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray | None,
                           demonstrated: bool, wall_time: float = 0.0) -> None:
        """Recorded steps of one episode, t = 0, 1, ...; reward NULL where the source did not record it."""
        rows = [(episode_id, t, to_blob(o), to_blob(a), None,
                 None if rewards is None else float(rewards[t]), int(demonstrated), 0, 0, wall_time)
                for t, (o, a) in enumerate(zip(obs, actions, strict=True))]
        with self.transaction():
            self.db.executemany("INSERT INTO steps VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)

    def add_tlx_submission(self, import_id: int, row: int, *, submitted: str, stamp: str, task: str,
                           answers: Sequence[int], duplicate_of: int | None, status: str, participant: int | None,
                           attempt: int | None, gap_minutes: float | None, candidates: Sequence[dict]) -> None:
        with self.transaction():
            self.db.execute("INSERT INTO tlx_submissions VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                            (import_id, row, submitted, stamp, task, json.dumps(list(answers)), duplicate_of,
                             status, participant, attempt, gap_minutes, json.dumps(list(candidates))))

    def add_imported_baseline(self, import_id: int, participant: int, task: str, attempt: int, method: str,
                              space: str, iteration: int, mean_return: float, returns: Sequence[float],
                              source: str) -> None:
        with self.transaction():
            self.db.execute("INSERT INTO imported_baselines VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                            (import_id, participant, task, attempt, method, space, iteration, float(mean_return),
                             json.dumps([float(r) for r in returns]), source))

    def add_imported_series(self, import_id: int, name: str, row: int, source: str, values: dict[str, Any]) -> None:
        with self.transaction():
            self.db.execute("INSERT INTO imported_series VALUES (?, ?, ?, ?, ?)",
                            (import_id, name, row, source, json.dumps(values, sort_keys=True)))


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


def open_readonly(data_dir: Path | str) -> sqlite3.Connection:
    """A read-only connection to a study database (for status, export and analysis).

    A file of an older schema version is read through a copy in memory, upgraded there: the file on
    disk is never written."""
    path = Path(data_dir) / DB_NAME
    if not path.exists():
        raise StoreError(f"no study data in {data_dir} (no {DB_NAME}): nobody has been run with this data "
                         "directory yet; check --data-dir (or the protocol's data_dir)")
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=60.0)
    db.row_factory = sqlite3.Row
    try:
        version = _schema_version(db)
        if version is None:
            raise StoreError(f"{path} is not a readable study database: it has no schema version (no meta table)")
        if version > SCHEMA_VERSION:
            raise StoreError(f"{path}: schema version {version}, this code reads versions up to {SCHEMA_VERSION}; "
                             "use a newer version of the platform")
        if version < SCHEMA_VERSION:
            memory = sqlite3.connect(":memory:", isolation_level=None)
            db.backup(memory)
            db.close()
            memory.execute("BEGIN")
            _migrate(memory, version)
            memory.execute("COMMIT")
            memory.row_factory = sqlite3.Row
            db = memory
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"{path} is not a readable study database: {exc}") from None
    return db


IMPORT_TABLES = ("imports", "import_files", "runs", "tlx_submissions", "imported_baselines", "imported_series")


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
            "participants": self.frame("SELECT * FROM participants ORDER BY participant, task"),
            "attempts": self.frame("SELECT * FROM attempts ORDER BY participant, task, attempt"),
            "sessions": self.frame("SELECT * FROM sessions ORDER BY id"),
            "conditions": self.frame("SELECT * FROM conditions ORDER BY participant, task, attempt, position"),
            "episodes": self.frame(
                f"SELECT e.* FROM episodes e {status} ORDER BY participant, task, attempt, condition, episode, id"),
            "evaluations": self.frame(
                "SELECT e.participant, e.task, e.attempt, e.condition, e.episode, v.mean_return, v.returns, v.seeds "
                "FROM evaluations v JOIN episodes e ON e.id = v.episode_id "
                "ORDER BY e.participant, e.task, e.attempt, e.condition, e.episode"),
            "questionnaires": self.frame(
                "SELECT * FROM questionnaires ORDER BY participant, task, attempt, condition"),
            "events": self.frame("SELECT * FROM events ORDER BY id"),
            "protocol_versions": self.frame(
                "SELECT hash, name, first_used, text FROM protocol_versions ORDER BY first_used"),
        }
        tables.update(self.import_tables())
        if include_steps:
            tables["steps"] = self.steps(include_unfinished, statuses=(RECORDING,))
        return tables

    def steps(self, include_unfinished: bool = False, statuses: Sequence[str] = ()) -> pd.DataFrame:
        """Steps with their episode's key; completed episodes only unless asked (``statuses`` adds more)."""
        wanted = ["completed", *statuses]
        where = "" if include_unfinished else "WHERE e.status IN (" + ", ".join("?" * len(wanted)) + ")"
        return pd.read_sql_query(
            f"SELECT e.participant, e.task, e.attempt, e.condition, e.episode, e.status AS episode_status, s.* "
            f"FROM steps s JOIN episodes e ON e.id = s.episode_id {where} "
            f"ORDER BY e.participant, e.task, e.attempt, e.condition, e.episode, e.id, s.t",
            self.db, params=() if include_unfinished else wanted)

    def step_counts(self) -> pd.DataFrame:
        """Stored steps per episode row: participant, task, attempt, condition, episode, status, steps."""
        return self.frame(
            "SELECT e.participant, e.task, e.attempt, e.condition, e.episode, e.status, COUNT(s.t) AS steps "
            "FROM episodes e LEFT JOIN steps s ON s.episode_id = e.id "
            "GROUP BY e.id ORDER BY e.participant, e.task, e.attempt, e.condition, e.episode")

    def import_tables(self) -> dict[str, pd.DataFrame]:
        """The provenance of imported data (empty frames for a study that was run here)."""
        order = {"imports": "id", "import_files": "import_id, path", "runs": "participant, task, attempt, started",
                 "tlx_submissions": "import_id, row", "imported_series": "import_id, name, row",
                 "imported_baselines": "participant, task, attempt, method, space, iteration"}
        return {name: self.frame(f"SELECT * FROM {name} ORDER BY {order[name]}") for name in IMPORT_TABLES}

    def imports(self) -> list[sqlite3.Row]:
        return self.db.execute("SELECT * FROM imports ORDER BY id").fetchall()

    def import_files(self, import_id: int) -> list[sqlite3.Row]:
        return self.db.execute("SELECT * FROM import_files WHERE import_id = ? ORDER BY path",
                               (import_id,)).fetchall()

    def protocol_texts(self) -> list[sqlite3.Row]:
        """Stored protocol versions (hash, text), oldest first, with the start of their latest session."""
        return self.db.execute(
            "SELECT v.hash, v.text, v.first_used, MAX(s.started) AS last_session FROM protocol_versions v "
            "LEFT JOIN sessions s ON s.protocol_hash = v.hash GROUP BY v.hash ORDER BY v.first_used").fetchall()

    # ---- small questions

    def latest_attempt(self, participant: int, task: str) -> sqlite3.Row | None:
        return self.db.execute("SELECT * FROM attempts WHERE participant = ? AND task = ? "
                               "ORDER BY attempt DESC LIMIT 1", (participant, task)).fetchone()

    def conditions(self, participant: int, task: str, attempt: int) -> list[sqlite3.Row]:
        return self.db.execute("SELECT * FROM conditions WHERE participant = ? AND task = ? AND attempt = ? "
                               "ORDER BY position", (participant, task, attempt)).fetchall()

    def completed_count(self, participant: int, task: str, attempt: int, condition: str) -> int:
        return int(self.db.execute(
            "SELECT COUNT(*) FROM episodes WHERE participant = ? AND task = ? AND attempt = ? AND condition = ? "
            "AND status = 'completed'", (participant, task, attempt, condition)).fetchone()[0])

    def max_episodes(self, participant: int, task: str, attempt: int) -> int | None:
        """The episodes per condition of the set's latest session (``--max-episodes`` or the protocol's)."""
        row = self.db.execute("SELECT max_episodes FROM sessions WHERE participant = ? AND task = ? AND attempt = ? "
                              "ORDER BY id DESC LIMIT 1", (participant, task, attempt)).fetchone()
        return None if row is None else int(row[0])

    def questionnaire_count(self, participant: int, task: str, attempt: int) -> int:
        return int(self.db.execute("SELECT COUNT(*) FROM questionnaires WHERE participant = ? AND task = ? "
                                   "AND attempt = ?", (participant, task, attempt)).fetchone()[0])

    def episode_timings(self, participant: int, task: str, attempt: int) -> list[dict[str, Any]]:
        """The step-timing records of a set's completed, non-practice episodes."""
        rows = self.db.execute("SELECT timing FROM episodes WHERE participant = ? AND task = ? AND attempt = ? "
                               "AND status = 'completed' AND practice = 0", (participant, task, attempt))
        return [json.loads(r[0]) for r in rows if r[0]]

    def completed_episodes_of(self, participants: Sequence[int]) -> int:
        """How many episodes these participants have completed (every set and attempt)."""
        if not participants:
            return 0
        marks = ",".join("?" * len(participants))
        return int(self.db.execute(f"SELECT COUNT(*) FROM episodes WHERE status = 'completed' "
                                   f"AND participant IN ({marks})", list(participants)).fetchone()[0])

    def counts(self) -> dict[str, int]:
        """Rows per kind: sets, completed non-practice episodes, evaluations, steps."""
        one = lambda sql: int(self.db.execute(sql).fetchone()[0])  # noqa: E731
        return {"participants": one("SELECT COUNT(*) FROM participants"),
                "episodes": one("SELECT COUNT(*) FROM episodes WHERE status = 'completed' AND practice = 0"),
                "evaluations": one("SELECT COUNT(*) FROM evaluations"),
                "steps": one("SELECT COUNT(*) FROM steps")}


# ------------------------------------------------------------------ one set's data, between stores
#
# A job that runs where this data directory cannot be reached (a Ray node) runs its set on a store of
# its own, seeded with the set's data from here, and gives back what that store then holds; the driver
# writes it here in one transaction. So this file keeps one writer, and the rows are the ones the
# session loop wrote (a resumed set resumes on the copy exactly as it would here).

ID_TABLES = ("sessions", "episodes", "events")  # keyed by an autoincrement id, renumbered on import
ID_REFERENCES = {("episodes", "session_id"): "sessions", ("steps", "episode_id"): "episodes",
                 ("evaluations", "episode_id"): "episodes", ("events", "session_id"): "sessions"}
KEYED_TABLES = {"protocol_versions": ("hash",), "participants": ("participant", "task"),
                "attempts": ("participant", "task", "attempt"),
                "conditions": ("participant", "task", "attempt", "condition"),
                "steps": ("episode_id", "t"), "evaluations": ("episode_id",),
                "questionnaires": ("participant", "task", "attempt", "condition", "instrument"),
                "decisions": ("participant", "task", "attempt", "condition")}
# keyed rows the session loop updates; the others are never rewritten
UPDATED_TABLES = ("attempts", "conditions", "decisions")
TRANSFER_ORDER = ("protocol_versions", "participants", "attempts", "sessions", "conditions", "episodes", "steps",
                  "evaluations", "questionnaires", "decisions", "events")
_OF_SET = "participant = ? AND task = ?"
_SELECT_SET = {
    "protocol_versions": "SELECT * FROM protocol_versions ORDER BY first_used",
    "participants": f"SELECT * FROM participants WHERE {_OF_SET}",
    "attempts": f"SELECT * FROM attempts WHERE {_OF_SET} ORDER BY attempt",
    "sessions": f"SELECT * FROM sessions WHERE {_OF_SET} ORDER BY id",
    "conditions": f"SELECT * FROM conditions WHERE {_OF_SET}",
    "episodes": f"SELECT * FROM episodes WHERE {_OF_SET} ORDER BY id",
    "steps": "SELECT s.* FROM steps s JOIN episodes e ON e.id = s.episode_id "
             "WHERE e.participant = ? AND e.task = ? ORDER BY s.episode_id, s.t",
    "evaluations": "SELECT v.* FROM evaluations v JOIN episodes e ON e.id = v.episode_id "
                   "WHERE e.participant = ? AND e.task = ?",
    "questionnaires": f"SELECT * FROM questionnaires WHERE {_OF_SET}",
    "decisions": f"SELECT * FROM decisions WHERE {_OF_SET}",
    "events": "SELECT v.* FROM events v JOIN sessions s ON s.id = v.session_id "
              "WHERE s.participant = ? AND s.task = ? ORDER BY v.id",
}


@dataclass
class SetData:
    """Every row and checkpoint file of one set (participant, task), and the protocol versions.

    ``base_ids``: per id table, the ids the destination store already holds for this set (those rows
    are updated on import, the others inserted under new ids).
    """

    participant: int
    task: str
    columns: dict[str, list[str]]
    rows: dict[str, list[tuple]]
    files: dict[str, bytes]  # path relative to the data directory -> content
    base_ids: dict[str, list[int]]

    def count(self, table: str) -> int:
        return len(self.rows.get(table, ()))


def _checkpoint_dirs(store: Store, participant: int, task: str) -> list[Path]:
    """The checkpoint folders of the set's attempts (as each attempt names it)."""
    rows = store.db.execute(f"SELECT checkpoints FROM attempts WHERE {_OF_SET} ORDER BY attempt",
                            (participant, task)).fetchall()
    return [store.data_dir / r[0] for r in rows]


def export_set(store: Store, participant: int, task: str) -> SetData:
    """Everything ``store`` holds of the set (participant, task) (call with the set's lock held)."""
    store.wait_for_files()
    store.flush_steps()
    columns, rows = {}, {}
    for table in TRANSFER_ORDER:
        params = () if table == "protocol_versions" else (participant, task)
        cur = store.db.execute(_SELECT_SET[table], params)
        columns[table] = [d[0] for d in cur.description]
        rows[table] = [tuple(r) for r in cur.fetchall()]
    files = {}
    for folder in _checkpoint_dirs(store, participant, task):
        for path in sorted(folder.glob("*.pt")) if folder.exists() else []:
            files[str(path.relative_to(store.data_dir))] = path.read_bytes()
    ids = {t: [r[columns[t].index("id")] for r in rows[t]] for t in ID_TABLES}
    return SetData(participant, task, columns, rows, files, ids)


def import_set(store: Store, data: SetData, *, keep_ids: bool = False) -> None:
    """Write ``data`` into ``store``: checkpoint files first (atomically), then every row in one transaction.

    ``keep_ids``: insert the rows under their own ids (a fresh store, as a job's working copy); otherwise
    rows whose id is in ``data.base_ids`` update the row of that id (the same set's, as the session loop
    left it), the others are inserted under new ids with their references renumbered, and keyed rows
    are inserted or updated by their key. Checkpoint files of the set that ``data`` no longer has are
    removed afterwards (derived state: the store prunes them the same way).
    """
    store.wait_for_files()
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
    for folder in _checkpoint_dirs(store, data.participant, data.task):
        for path in folder.glob("*.pt") if folder.exists() else []:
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


def _write_bytes_atomic(path: Path, content: bytes, resumes: str = "") -> None:
    """``content`` to ``path`` through a synced temporary file and a rename; a failed write leaves no
    temporary file and is one StoreError saying how to go on (``resumes``: what the rerun does)."""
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
                         f"the directory) and run the same command again{resumes}") from None
