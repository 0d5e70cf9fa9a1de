"""Sets (participant, task): people who do several tasks, their seeds and orders, and stores of schema 1."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from study import design
from study.protocol import ProtocolError, load_protocol, parse_protocol
from study.store import SCHEMA_VERSION, Store, StoreReader
from study.tables import load_tables

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "protocols" / "demo.yaml"
V1 = ROOT / "tests" / "fixtures" / "store_v1" / "study.db"

TWO_TASKS = """\
name: two-tasks
seed: 5
conditions:
  - {id: tips, method: tips, space: state, label: Teach}
  - {id: dcoach, method: dcoach, space: action, label: Correct}
tasks:
  - task: cartpole
    participants: "1-4"
  - task: reacher
    participants: "2,3,5"
    overrides: {n_explore: 300, fdm_epochs: 5, max_steps: 60}
episodes: {max_per_condition: 1, evaluation_rollouts: 1, practice: 0}
"""


def study(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", COLUMNS="200")
    result = subprocess.run([sys.executable, "-m", "study_cli", *args], cwd=ROOT, env=env, capture_output=True,
                            text=True, timeout=600)
    if check and result.returncode != 0:
        raise AssertionError(f"study {' '.join(args)} exited {result.returncode}:\n{result.stderr}")
    return result


def test_a_participant_in_groups_of_several_tasks_has_one_set_per_task() -> None:
    p = parse_protocol(TWO_TASKS)
    assert p.participant_ids() == [1, 2, 3, 4, 5]
    assert p.sets() == [(1, "cartpole"), (2, "cartpole"), (2, "reacher"), (3, "cartpole"), (3, "reacher"),
                        (4, "cartpole"), (5, "reacher")]
    assert p.tasks_of(2) == ["cartpole", "reacher"] and p.make_task(2, "reacher").max_steps == 60
    assert p.make_task(1).name == "cartpole"  # one task: it need not be named
    with pytest.raises(ProtocolError, match=r"participant 2: does several tasks \(cartpole, reacher\)"):
        p.make_task(2)
    with pytest.raises(ProtocolError, match=r"participant 1: does not do task 'reacher'; their tasks: cartpole"):
        p.group_index(1, "reacher")
    rows = design.plan_table(p)
    assert [(r["participant"], r["task"]) for r in rows] == p.sets()


def test_each_set_has_its_own_order_and_seed_and_single_task_seeds_stay() -> None:
    p = parse_protocol(TWO_TASKS)
    # the order within each task's group, as before: participant k of the group gets sequence k
    cart = {pid: design.assign(p, pid, "cartpole").conditions for pid in (1, 2)}
    reach = {pid: design.assign(p, pid, "reacher").conditions for pid in (2, 3)}
    assert cart[1] != cart[2] and reach[2] == cart[1] and reach[3] == cart[2]
    # a participant's first task keeps the participant seed; another task gets a seed of its own
    assert design.assign(p, 1, "cartpole").seed == design.participant_seed(5, 1)
    assert design.assign(p, 2, "cartpole").seed == design.participant_seed(5, 2)
    assert design.assign(p, 5, "reacher").seed == design.participant_seed(5, 5)
    assert design.assign(p, 2, "reacher").seed not in {design.participant_seed(5, q) for q in range(1, 6)}
    # adding a task to participant 1 leaves the seed and order of their CartPole set as they were
    more = parse_protocol(TWO_TASKS.replace('participants: "2,3,5"', 'participants: "1,2,3,5"'))
    assert design.assign(more, 1, "cartpole") == design.assign(p, 1, "cartpole")
    # the shipped protocols, one task per person: the seed is the participant seed, as it always was
    demo = load_protocol(DEMO)
    assert [design.assign(demo, q).seed for q in demo.participant_ids()] == [
        design.participant_seed(demo.seed, q) for q in demo.participant_ids()]


def test_one_id_twice_in_one_task_is_refused() -> None:
    text = TWO_TASKS.replace("task: reacher", "task: cartpole").replace("    overrides: {n_explore: 300, "
                                                                        "fdm_epochs: 5, max_steps: 60}\n", "")
    with pytest.raises(ProtocolError, match=r"ids 2-3 are also given to tasks\[0\]"):
        parse_protocol(text)


def test_run_takes_a_person_through_their_next_unfinished_set(tmp_path: Path) -> None:
    protocol = tmp_path / "two.yaml"
    protocol.write_text(TWO_TASKS)
    data = tmp_path / "data"
    common = ["--protocol", str(protocol), "--data-dir", str(data), "--simulated"]
    first = study("run", "--participant", "2", *common)
    assert "participant 2, cartpole (attempt 1) completed" in first.stdout
    second = study("run", "--participant", "2", *common)
    assert "participant 2, reacher (attempt 1) completed" in second.stdout
    done = study("run", "--participant", "2", *common, check=False)
    assert done.returncode == 2 and "has completed every set (cartpole, reacher)" in done.stderr
    ambiguous = study("run", "--participant", "2", *common, "--redo", check=False)
    assert ambiguous.returncode == 2 and "--task" in ambiguous.stderr
    study("run", "--participant", "2", *common, "--redo", "--task", "reacher")
    wrong = study("run", "--participant", "1", *common, "--task", "reacher", check=False)
    assert wrong.returncode == 2 and "does not do task 'reacher'" in wrong.stderr
    t = load_tables(data, include_steps=False)
    attempts = t["attempts"].set_index(["participant", "task"])["attempt"].groupby(level=[0, 1]).max()
    assert attempts.to_dict() == {(2, "cartpole"): 1, (2, "reacher"): 2}
    seeds = t["participants"].set_index("task")["seed"]
    assert seeds["cartpole"] == design.participant_seed(5, 2) and seeds["reacher"] != seeds["cartpole"]
    status = study("status", "--protocol", str(protocol), "--data-dir", str(data))
    lines = [line for line in status.stdout.splitlines() if "│ 2 " in line or line.startswith("│ 2")]
    assert len([line for line in lines if "cartpole" in line or "reacher" in line]) == 2
    export = tmp_path / "export"
    study("export", "--data-dir", str(data), "--out", str(export))  # --data-dir alone: the stored protocol
    episodes = pd.read_csv(export / "episodes.csv")
    assert set(zip(episodes["participant"], episodes["task"], strict=True)) == {(2, "cartpole"), (2, "reacher")}


# ----------------------------------------------------------------------------------------------- schema 1


def test_a_store_of_schema_1_is_read_without_being_written_and_analysed(tmp_path: Path) -> None:
    data = tmp_path / "data"
    data.mkdir()
    shutil.copy(V1, data / "study.db")
    original = (data / "study.db").read_bytes()
    with StoreReader(data) as reader:
        tables = reader.raw_tables(include_steps=True, include_unfinished=False)
    assert (data / "study.db").read_bytes() == original  # read through an upgraded copy in memory
    assert sorted(zip(tables["participants"]["participant"], tables["participants"]["task"], strict=True)) == [
        (1, "cartpole"), (5, "reacher")]
    assert set(tables["episodes"]["task"]) == {"cartpole", "reacher"}
    assert tables["attempts"]["checkpoints"].tolist() == ["checkpoints/p001/a1", "checkpoints/p005/a1"]
    out = tmp_path / "report"
    study("analyze", "--data-dir", str(data), "--out", str(out), "--skip-baselines")  # no protocol file
    assert (data / "study.db").read_bytes() == original
    t51 = pd.read_csv(out / "tables" / "table_5_1.csv")
    assert set(t51["task"]) == {"cartpole", "reacher"} and set(t51["n"]) == {1}
    assert "Data quality" in (out / "index.html").read_text()


def test_a_store_of_schema_1_is_upgraded_in_place_and_runs_on(tmp_path: Path) -> None:
    data = tmp_path / "data"
    data.mkdir()
    shutil.copy(V1, data / "study.db")
    in_memory = load_tables(data)
    store = Store(data)
    assert store.upgraded_from == 1
    store.close()
    on_disk = load_tables(data)
    for name in ("participants", "attempts", "conditions", "episodes", "evaluations", "questionnaires", "steps"):
        pd.testing.assert_frame_equal(in_memory[name], on_disk[name], obj=name)
    with StoreReader(data) as reader:
        assert int(reader.db.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()[0]) == \
            SCHEMA_VERSION
    again = Store(data)
    assert again.upgraded_from is None
    again.close()
    common = ["--data-dir", str(data), "--simulated", "--max-episodes", "1"]  # the protocol stored with the data
    done = study("run", "--participant", "1", *common, check=False)
    assert done.returncode == 2 and "has completed cartpole" in done.stderr
    study("run", "--participant", "2", *common)
    t = load_tables(data, include_steps=False)
    assert sorted(set(zip(t["attempts"]["participant"], t["attempts"]["task"], strict=True))) == [
        (1, "cartpole"), (2, "cartpole"), (5, "reacher")]
    assert t["attempts"].set_index("participant").loc[2, "checkpoints"] == "checkpoints/p002/cartpole/a1"
