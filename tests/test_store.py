"""The SQLite store on its own: durability rules, refusals, checkpoints."""

from __future__ import annotations

import multiprocessing
import sqlite3
from pathlib import Path

import numpy as np
import pytest
import torch

from study.state_format import load_state
from study.store import EpisodeKey, Store, StoreError, open_readonly


def make_store(tmp_path: Path, **kwargs) -> tuple[Store, int]:
    store = Store(tmp_path, **kwargs)
    store.record_protocol("demo", "abc", "name: demo\n", {"name": "demo"})
    store.ensure_participant(1, "cartpole", 0, ["a", "b"], 42)
    attempt = store.new_attempt(1, "cartpole", simulated=True)
    session = store.begin_session(1, "cartpole", attempt, "abc", "0.1", None, True, 5)
    return store, session


def add_steps(store: Store, episode_id: int, n: int) -> None:
    for t in range(n):
        store.add_step(episode_id, t, np.arange(4) + t, 1, np.array([1], dtype=np.int8), 1.0, True,
                       False, t == n - 1, 0.0)


def test_finished_episode_is_committed_once_with_its_evaluation(tmp_path: Path) -> None:
    store, session = make_store(tmp_path)
    ep = store.begin_episode(EpisodeKey(1, "cartpole", 1, "a", 0), 7, False, session)
    add_steps(store, ep, 10)
    store.finish_episode(ep, episode_return=10.0, length=10, feedback_steps=10, terminated=False,
                         participant_stopped=None, timing={}, evaluation=([1, 2], [5.0, 7.0]))
    db = open_readonly(tmp_path)
    assert db.execute("SELECT COUNT(*) FROM steps").fetchone()[0] == 10
    assert db.execute("SELECT mean_return FROM evaluations").fetchone()[0] == 6.0
    obs = np.frombuffer(db.execute("SELECT obs FROM steps WHERE t = 3").fetchone()[0], dtype=np.float32)
    np.testing.assert_array_equal(obs, [3, 4, 5, 6])
    # a second completed row of the same episode is impossible
    ep2 = store.begin_episode(EpisodeKey(1, "cartpole", 1, "a", 0), 7, False, session)
    with pytest.raises(sqlite3.IntegrityError):
        store.finish_episode(ep2, episode_return=1.0, length=1, feedback_steps=0, terminated=False,
                             participant_stopped=None, timing={}, evaluation=None)


class _InterruptedAfterBegin:
    """The store's SQLite connection, where a Ctrl-C lands just after the next BEGIN returns."""

    def __init__(self, db: sqlite3.Connection) -> None:
        self.db = db

    def execute(self, sql: str, *args: object) -> sqlite3.Cursor:
        cursor = self.db.execute(sql, *args)
        if sql.startswith("BEGIN"):
            raise KeyboardInterrupt
        return cursor

    def __getattr__(self, name: str) -> object:
        return getattr(self.db, name)


def test_an_interrupt_just_after_begin_leaves_no_open_transaction(tmp_path: Path) -> None:
    """The session of a run stopped by Ctrl-C is marked interrupted on disk, wherever the signal lands."""
    store, session = make_store(tmp_path)
    real = store.db
    store.db = _InterruptedAfterBegin(real)
    with pytest.raises(KeyboardInterrupt):
        store.log_event(session, "never written")
    store.db = real
    assert not real.in_transaction
    store.end_session(session, "interrupted")  # what the run does on its way out
    db = open_readonly(tmp_path)
    assert db.execute("SELECT status FROM sessions WHERE id = ?", (session,)).fetchone()[0] == "interrupted"
    assert db.execute("SELECT COUNT(*) FROM events WHERE kind = 'never written'").fetchone()[0] == 0


def test_steps_are_flushed_during_an_episode(tmp_path: Path) -> None:
    store, session = make_store(tmp_path, flush_seconds=0.0)
    ep = store.begin_episode(EpisodeKey(1, "cartpole", 1, "a", 0), 7, False, session)
    add_steps(store, ep, 5)
    reader = open_readonly(tmp_path)  # another connection sees them before the episode ends
    assert reader.execute("SELECT COUNT(*) FROM steps").fetchone()[0] == 5


def test_a_restarted_episode_keeps_the_interrupted_one(tmp_path: Path) -> None:
    store, session = make_store(tmp_path, flush_seconds=0.0)
    first = store.begin_episode(EpisodeKey(1, "cartpole", 1, "a", 0), 7, False, session)
    add_steps(store, first, 3)
    second = store.begin_episode(EpisodeKey(1, "cartpole", 1, "a", 0), 7, False, session)
    assert store.episode(first)["status"] == "interrupted" and store.episode(second)["status"] == "running"
    db = open_readonly(tmp_path)
    assert db.execute("SELECT COUNT(*) FROM steps WHERE episode_id = ?", (first,)).fetchone()[0] == 3


def test_questionnaire_answers_are_never_overwritten(tmp_path: Path) -> None:
    store, _ = make_store(tmp_path)
    store.save_questionnaire(1, "cartpole", 1, "a", "nasa_tlx", "raw10", {"ratings": {"mental": 3}})
    with pytest.raises(StoreError, match="never overwritten"):
        store.save_questionnaire(1, "cartpole", 1, "a", "nasa_tlx", "raw10", {"ratings": {"mental": 9}})
    assert '"mental": 3' in store.questionnaire(1, "cartpole", 1, "a", "nasa_tlx")["answers"]


def test_changed_assignment_is_refused(tmp_path: Path) -> None:
    store, _ = make_store(tmp_path)
    with pytest.raises(StoreError, match="Refusing to mix"):
        store.ensure_participant(1, "cartpole", 0, ["b", "a"], 42)


def test_checkpoints_are_atomic_and_pruned(tmp_path: Path) -> None:
    store, _ = make_store(tmp_path)
    for k in range(3):
        store.save_checkpoint(1, "cartpole", 1, "a", k, {"k": k, "weights": np.full(10, k)})
    assert store.load_checkpoint(1, "cartpole", 1, "a", 2)["k"] == 2
    assert not list(store.checkpoint_dir(1, "cartpole", 1).glob("*.tmp*"))
    store.prune_checkpoints(1, "cartpole", 1, "a", keep_episode=2)
    store.wait_for_files()
    assert sorted(p.name for p in store.checkpoint_dir(1, "cartpole", 1).iterdir()) == ["a.ep002.pt"]
    with pytest.raises(StoreError, match="checkpoint .* missing"):
        store.load_checkpoint(1, "cartpole", 1, "a", 1)


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty"])
def test_a_damaged_checkpoint_is_one_error_naming_the_file(tmp_path: Path, damage: str) -> None:
    store, _ = make_store(tmp_path)
    path = store.save_checkpoint(1, "cartpole", 1, "a", 0, {"k": 0, "weights": torch.ones(100)})
    store.wait_for_files()
    content = path.read_bytes()
    damaged = {"truncated": content[: len(content) // 2], "garbage": b"\x00not a checkpoint" * 20, "empty": b""}[damage]
    path.write_bytes(damaged)
    with pytest.raises(StoreError, match=r"a\.ep000\.pt after episode 1 cannot be read .*--redo"):
        store.load_checkpoint(1, "cartpole", 1, "a", 0)
    assert path.read_bytes() == damaged  # left as it was found


def test_each_prune_removes_every_older_checkpoint(tmp_path: Path) -> None:
    store, _ = make_store(tmp_path)
    folder = store.checkpoint_dir(1, "cartpole", 1)
    for k in range(4):
        store.save_checkpoint(1, "cartpole", 1, "a", k, {"k": k})
        store.prune_checkpoints(1, "cartpole", 1, "a", keep_episode=k)
    store.wait_for_files()
    assert sorted(p.name for p in folder.iterdir()) == ["a.ep003.pt"]
    # files another process left behind (it died before pruning; a version-2 store's decision files)
    # go at the next process's first prune
    for name in ("a.ep000.pt", "a.ep001.decision.pt", "a.ep004.decision.pt"):
        (folder / name).write_bytes(b"")
    store.close()
    again = Store(tmp_path)
    again.save_checkpoint(1, "cartpole", 1, "a", 4, {"k": 4})
    again.prune_checkpoints(1, "cartpole", 1, "a", keep_episode=4)
    again.wait_for_files()
    assert sorted(p.name for p in folder.iterdir()) == ["a.ep004.decision.pt", "a.ep004.pt"]


def test_an_episode_is_committed_only_once_its_checkpoint_is_on_disk(tmp_path: Path) -> None:
    store, session = make_store(tmp_path)
    big = {"weights": np.arange(4_000_000, dtype=np.float64)}  # 32 MB: written long after save returns
    path = store.save_checkpoint(1, "cartpole", 1, "a", 0, big)
    ep = store.begin_episode(EpisodeKey(1, "cartpole", 1, "a", 0), 7, False, session)
    store.finish_episode(ep, episode_return=1.0, length=1, feedback_steps=0, terminated=False,
                         participant_stopped=None, timing={}, evaluation=None)
    assert path.exists() and not list(path.parent.glob("*.tmp*"))  # complete when the commit returns
    np.testing.assert_array_equal(load_state(path)["weights"], big["weights"])


def test_a_failed_background_checkpoint_write_fails_the_commit_and_keeps_the_episode_open(tmp_path: Path) -> None:
    store, session = make_store(tmp_path)
    blocker = store.checkpoint_dir(1, "cartpole", 1)
    blocker.parent.mkdir(parents=True, exist_ok=True)
    blocker.write_bytes(b"a file where the folder should be")
    store.save_checkpoint(1, "cartpole", 1, "a", 0, {"k": 0})
    ep = store.begin_episode(EpisodeKey(1, "cartpole", 1, "a", 0), 7, False, session)
    with pytest.raises(StoreError, match=r"cannot write the checkpoint .*a\.ep000\.pt.*run the same command again"):
        store.finish_episode(ep, episode_return=1.0, length=1, feedback_steps=0, terminated=False,
                             participant_stopped=None, timing={}, evaluation=None)
    assert store.episode(ep)["status"] == "running"
    store.wait_for_files()  # the error was raised once


def finished_episode(store: Store, session: int, condition: str, k: int) -> int:
    ep = store.begin_episode(EpisodeKey(1, "cartpole", 1, condition, k), 7, False, session)
    store.finish_episode(ep, episode_return=1.0, length=1, feedback_steps=0, terminated=False,
                         participant_stopped=None, timing={}, evaluation=None)
    return ep


def test_a_decision_is_stored_with_the_participants_state_the_latest_per_condition(tmp_path: Path) -> None:
    store, session = make_store(tmp_path)
    for k in range(3):
        store.record_decision(finished_episode(store, session, "a", k), stopped=k == 2,
                              participant_state={"after": k})
    store.record_decision(finished_episode(store, session, "b", 0), stopped=False, participant_state={"after": 9})
    assert store.load_decision(1, "cartpole", 1, "a", 2) == {"go_on": False, "participant": {"after": 2}}
    assert store.load_decision(1, "cartpole", 1, "a", 1) is None  # replaced by the next one
    assert store.load_decision(1, "cartpole", 1, "b", 0) == {"go_on": True, "participant": {"after": 9}}
    db = open_readonly(tmp_path)
    assert db.execute("SELECT COUNT(*) FROM decisions").fetchone()[0] == 2
    assert [r[0] for r in db.execute("SELECT participant_stopped FROM episodes ORDER BY id")] == [0, 0, 1, 0]
    assert not any(store.checkpoint_dir(1, "cartpole", 1).glob("*decision*"))


def test_a_version_2_stores_decision_file_is_still_read(tmp_path: Path) -> None:
    store, session = make_store(tmp_path)
    finished_episode(store, session, "a", 0)
    path = store.legacy_decision_path(1, "cartpole", 1, "a", 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"go_on": True, "participant": {"after": 0}}, path)
    assert store.load_decision(1, "cartpole", 1, "a", 0) == {"go_on": True, "participant": {"after": 0}}
    assert store.load_decision(1, "cartpole", 1, "a", 1) is None


def _hold_lock(path: str, ready, release) -> None:
    store = Store(path)
    lock = store.lock_participant(1, "cartpole")
    ready.set()
    release.wait(10)
    lock.release()


def test_a_participant_can_be_run_by_one_process_at_a_time(tmp_path: Path) -> None:
    make_store(tmp_path)
    ctx = multiprocessing.get_context("spawn")
    ready, release = ctx.Event(), ctx.Event()
    holder = ctx.Process(target=_hold_lock, args=(str(tmp_path), ready, release))
    holder.start()
    try:
        assert ready.wait(20)
        with pytest.raises(StoreError, match=f"another process \\(pid {holder.pid}\\)"):
            Store(tmp_path).lock_participant(1, "cartpole")
    finally:
        release.set()
        holder.join(10)
    Store(tmp_path).lock_participant(1, "cartpole").release()  # free again once the holder is gone


def test_not_a_database_gives_a_clear_error(tmp_path: Path) -> None:
    (tmp_path / "study.db").write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(StoreError, match="not a readable study database"):
        Store(tmp_path)
    with pytest.raises(StoreError, match="no study data"):
        open_readonly(tmp_path / "nowhere")
