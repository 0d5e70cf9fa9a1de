"""`study import tips2020` on a miniature of the 2020 layout (tests/fixtures/legacy_mini, made-up numbers)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import pickle
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.baselines import SUCCESSFUL, WHOLE_RECORDING, BaselineSettings, compute_baselines
from study.importers.safe_pickle import UnsafePickleError, loads
from study.importers.tips2020 import import_tips2020
from study.location import stored_protocol
from study.store import StoreError
from study.tables import load_tables
from tips.agents.gail import GAILConfig

ROOT = Path(__file__).resolve().parents[1]
MINI = ROOT / "tests" / "fixtures" / "legacy_mini"
SHEET = "Participant Task Load Questionnaire.csv"


def study(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", COLUMNS="200")
    result = subprocess.run([sys.executable, "-m", "study_cli", *args], cwd=ROOT, env=env, capture_output=True,
                            text=True, timeout=600)
    if check and result.returncode != 0:
        raise AssertionError(f"study {' '.join(args)} exited {result.returncode}:\n{result.stderr}")
    return result


@pytest.fixture(scope="module")
def imported(tmp_path_factory: pytest.TempPathFactory) -> Path:
    data = tmp_path_factory.mktemp("imported") / "data"
    import_tips2020(MINI, data)
    return data


def dump(data: Path) -> dict[str, list]:
    """Every row of every table (the database's content, whatever its file's bytes)."""
    db = sqlite3.connect(data / "study.db")
    names = [r[0] for r in db.execute("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")]
    out = {n: sorted(db.execute(f"SELECT * FROM {n}").fetchall(), key=repr) for n in names}
    db.close()
    return out


# ------------------------------------------------------------------------------------------ what is imported


def test_every_file_is_imported_or_skipped_with_its_reason_and_its_sha256(imported: Path) -> None:
    t = load_tables(imported, include_steps=False)
    files = t["import_files"].set_index("path")
    on_disk = sorted(p.relative_to(MINI).as_posix() for p in MINI.rglob("*") if p.is_file())
    assert sorted(files.index) == on_disk
    assert set(files["status"]) == {"imported", "skipped"} and (files["reason"].str.len() > 0).all()
    for rel in on_disk:
        assert files.loc[rel, "sha256"] == hashlib.sha256((MINI / rel).read_bytes()).hexdigest()
    assert files.loc["P1/TIPS/cartpole/notes.md", "status"] == "skipped"
    assert "not a file of a TIPS / D-COACH run" in files.loc["P1/TIPS/cartpole/notes.md", "reason"]
    assert "TensorFlow checkpoint" in files.loc["P1/TIPS/cartpole/session/checkpoint", "reason"]
    assert files.loc["README.md", "status"] == "skipped"
    assert files.loc["P1/TeleOp_Actions/reacher/Reacher-v2.pkl", "status"] == "imported"
    imp = t["imports"].iloc[0]
    assert imp["source"] == str(MINI) and imp["importer_version"].startswith("tips2020-")
    digest = hashlib.sha256("".join(f"{p}\t{files.loc[p, 'sha256']}\n" for p in on_disk).encode()).hexdigest()
    assert imp["files_sha256"] == digest


def test_sets_conditions_and_runs_outside_the_design(imported: Path) -> None:
    t = load_tables(imported, include_steps=False)
    assert sorted(zip(t["participants"]["participant"], t["participants"]["task"], strict=True)) == [
        (1, "cartpole"), (1, "reacher"), (2, "cartpole")]
    protocol = stored_protocol(imported)
    assert protocol.tasks_of(1) == ["cartpole", "reacher"] and protocol.tasks_of(2) == ["cartpole"]
    assert protocol.counterbalancing == "recorded" and protocol.make_task(1, "reacher").max_steps == 490
    runs = t["runs"].set_index(["participant", "task", "condition"])
    assert runs.loc[(1, "reacher", "tips_run2"), "role"].startswith("run 2 of tips")
    assert runs.loc[(1, "reacher", "tips"), "role"] == "design"
    assert runs.loc[(2, "cartpole", "tips_initpolicy"), "role"].startswith("outside the design")
    order = t["conditions"].query("participant == 2 and task == 'cartpole'").sort_values("position")["condition"]
    assert list(order) == ["teleop_state", "teleop_action", "tips", "dcoach", "tips_initpolicy"]  # by start time


def test_learning_runs_keep_evaluations_rollouts_rates_and_teaching_returns(imported: Path) -> None:
    t = load_tables(imported, include_steps=False)
    e = t["episodes"].set_index(["participant", "task", "condition", "episode"])
    ev = t["evaluations"].set_index(["participant", "task", "condition", "episode"])
    # episode_reward glued to the next log line ("25.0FDM train: ...")
    assert [e.loc[(1, "cartpole", "tips", k), "return"] for k in (0, 1)] == [25.0, 200.0]
    assert e.loc[(1, "cartpole", "tips", 0), "feedback_rate"] == pytest.approx(0.6)
    rollouts = json.loads(ev.loc[(1, "cartpole", "tips", 0), "returns"])
    assert len(rollouts) == 3 and np.mean(rollouts) == pytest.approx(ev.loc[(1, "cartpole", "tips", 0), "mean_return"],
                                                                      abs=1e-5)
    # no feedback_rate column; rows 3-4 written in another format, after the log stopped
    dcoach = [(1, "reacher", "dcoach", k) for k in range(4)]
    assert [ev.loc[k, "mean_return"] for k in dcoach] == [-90.0, -60.0, -40.0, -38.0]
    assert e.loc[dcoach, "feedback_rate"].isna().all()
    assert [len(json.loads(ev.loc[k, "returns"])) for k in dcoach] == [3, 3, 0, 0]
    assert e.loc[dcoach[:2], "return"].tolist() == [-80.0, -50.0] and e.loc[dcoach[2:], "return"].isna().all()
    assert (t["episodes"]["seed"] == -1).all()  # the 2020 code recorded no environment seeds


def test_teleoperation_steps_are_split_where_they_can_be_and_kept_whole_where_not(imported: Path) -> None:
    t = load_tables(imported)
    steps = t["steps"]
    reacher = steps[(steps["task"] == "reacher") & (steps["condition"] == "teleop_action")]
    assert sorted(reacher["episode"].unique()) == [0, 1, 2] and (reacher["episode_status"] == "completed").all()
    assert reacher.groupby("episode").size().tolist() == [40, 40, 40]
    assert reacher.filter(like="obs_").shape[1] == 10  # Reacher-v2's 11 numbers, the always-0 z dropped
    cart = steps[(steps["task"] == "cartpole") & (steps["condition"] == "teleop_action") & (steps["participant"] == 1)]
    assert set(cart["episode"]) == {-1} and set(cart["episode_status"]) == {"recording"}
    assert set(cart["action_0"]) <= {0.0, 1.0} and (cart["demonstrated"] == 1).all() and cart["reward"].isna().all()
    # the recording is not an episode: the returns are the .csv's three
    eps = t["episodes"].query("participant == 1 and task == 'cartpole' and condition == 'teleop_action'")
    assert eps["return"].tolist() == [30.0, 60.0, 45.0]


def test_questionnaire_submissions_are_matched_by_time_and_duplicates_left_out(imported: Path) -> None:
    t = load_tables(imported, include_steps=False)
    subs = t["tlx_submissions"].set_index("row")
    assert subs["status"].to_dict() == {1: "matched", 2: "duplicate", 3: "matched", 4: "unmatched", 5: "matched"}
    assert subs.loc[2, "duplicate_of"] == 1
    assert subs.loc[[1, 3, 5], "gap_minutes"].tolist() == [12.0, -3.0, 30.0]  # one stamped before its set's last run
    assert subs.loc[[1, 3, 5], "participant"].tolist() == [1, 1, 2]
    q = t["questionnaires"]
    assert q.groupby(["participant", "task"]).size().to_dict() == {(1, "cartpole"): 4, (1, "reacher"): 4,
                                                                   (2, "cartpole"): 4}
    tips = json.loads(q.query("participant == 1 and task == 'cartpole' and condition == 'tips'")["answers"].iloc[0])
    assert tips["ratings"]["performance"] == 1 and tips["source"]["form_performance"] == 9  # 10 - the form's 9
    assert tips["ratings"]["mental"] == 3


def test_bc_results_and_the_fishing_run_are_imported(imported: Path) -> None:
    t = load_tables(imported, include_steps=False)
    bc = t["imported_baselines"]
    assert bc[["participant", "task", "space"]].drop_duplicates().values.tolist() == [[2, "cartpole", "state"]]
    assert bc["mean_return"].tolist() == [150.0, 190.0]
    assert [json.loads(r) for r in bc["returns"]] == [[149.0, 151.0, 150.0], [189.0, 191.0, 190.0]]
    fishing = t["imported_series"]
    assert (fishing["name"] == "fishing").sum() == 100


def test_the_same_files_again_change_nothing(imported: Path, tmp_path: Path) -> None:
    copy = tmp_path / "data"
    shutil.copytree(imported, copy)
    before = dump(copy)
    result = study("import", "tips2020", str(MINI), "--data-dir", str(copy))
    assert "already imported unchanged" in result.stdout
    assert dump(copy) == before


def test_a_participant_folder_linked_in_from_elsewhere_is_imported_like_a_copy(imported: Path, tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere"
    shutil.copytree(MINI / "P2", elsewhere / "P2")
    tree = tmp_path / "trials"
    shutil.copytree(MINI, tree, ignore=lambda folder, names: ["P2"] if Path(folder) == MINI else [])
    (tree / "P2").symlink_to(elsewhere / "P2", target_is_directory=True)
    (elsewhere / "P2" / "again").symlink_to(tree, target_is_directory=True)  # a loop: walked once
    linked = tmp_path / "linked"
    import_tips2020(tree, linked)
    # the same files under the same names and contents: the copy's store takes them as already imported
    assert {k: len(v) for k, v in dump(linked).items()} == {k: len(v) for k, v in dump(imported).items()}
    copy = tmp_path / "copy"
    shutil.copytree(imported, copy)
    assert "already imported unchanged" in study("import", "tips2020", str(tree), "--data-dir", str(copy)).stdout

    (tree / "P1" / "DCOACH" / "cartpole" / "1204181800_0.csv").symlink_to(tmp_path / "gone.csv")
    fresh = tmp_path / "fresh"
    result = study("import", "tips2020", str(tree), "--data-dir", str(fresh), check=False)
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    assert "P1/DCOACH/cartpole/1204181800_0.csv: a link to" in result.stderr and "does not exist" in result.stderr
    assert not (fresh / "study.db").exists()


def test_a_changed_file_is_refused_unless_reimported_as_new_attempts(imported: Path, tmp_path: Path) -> None:
    source, copy = tmp_path / "trials", tmp_path / "data"
    shutil.copytree(MINI, source)
    shutil.copytree(imported, copy)
    # the same content elsewhere is another source: the files' hashes decide, not the path
    csv = source / "P2/TIPS/cartpole/1304181200_0.csv"
    csv.write_text(csv.read_text().replace("200.000000", "199.000000"))
    before = dump(copy)
    refused = study("import", "tips2020", str(source), "--data-dir", str(copy), check=False)
    assert refused.returncode == 2 and "P2/TIPS/cartpole/1304181200_0.csv" in refused.stderr
    assert "--reimport" in refused.stderr and dump(copy) == before
    study("import", "tips2020", str(source), "--data-dir", str(copy), "--reimport")
    t = load_tables(copy, include_steps=False)
    assert sorted(t["attempts"].groupby(["participant", "task"])["attempt"].max().unique()) == [2]
    assert len(t["imports"]) == 2
    ev = t["evaluations"].set_index(["participant", "task", "attempt", "condition", "episode"])["mean_return"]
    assert ev.loc[(2, "cartpole", 1, "tips", 1)] == 200.0 and ev.loc[(2, "cartpole", 2, "tips", 1)] == 199.0


def test_keep_duplicate_tlx_matches_a_duplicate_like_any_submission(tmp_path: Path) -> None:
    import_tips2020(MINI, tmp_path / "data", keep_duplicate_tlx=True)
    subs = load_tables(tmp_path / "data", include_steps=False)["tlx_submissions"].set_index("row")
    # the duplicate competes for its set with the original, 12 minutes after the set's last run against 135
    assert subs.loc[1, "status"] == "matched" and subs.loc[2, "status"] == "unmatched"
    assert json.loads(subs.loc[2, "candidates"]) == [{"participant": 1, "task": "cartpole", "gap_minutes": 135.0}]


# ------------------------------------------------------------------------------------------ bad input


def _damage(tree: Path, kind: str) -> str:
    """Break the copy ``tree`` one way; the file the error must name."""
    if kind == "malformed row":
        rel = "P1/DCOACH/cartpole/1204101000_0.csv"
        path = tree / rel
        path.write_text(path.read_text().replace("2 , 90.000000", "2 , ninety"))
    elif kind == "unsafe pickle":
        rel = "P1/TeleOp_States/reacher/Reacher-v2.pkl"
        (tree / rel).write_bytes(pickle.dumps({"observations": [os.system], "actions": []}, protocol=3))
    elif kind == "not a dict":
        rel = "P2/TeleOp_States/cartpole/CartPole-v0.pkl"
        (tree / rel).write_bytes(pickle.dumps([np.zeros(4)], protocol=3))
    elif kind == "missing column":
        rel = "P2/TeleOp_Actions/cartpole/1304180600.csv"
        path = tree / rel
        path.write_text(path.read_text().replace("iteration,reward,average_reward", "iteration,score,average_reward"))
    elif kind == "rating out of range":
        rel = SHEET
        path = tree / rel
        path.write_text(path.read_text().replace('"Reacher","8","7"', '"Reacher","11","7"'))
    elif kind == "bad stem":
        rel = "P2/DCOACH/cartpole/3213181800_0.csv"
        (tree / "P2/DCOACH/cartpole/1304181800_0.csv").rename(tree / rel)
    else:
        raise ValueError(kind)
    return rel


@pytest.mark.parametrize("kind", ["malformed row", "unsafe pickle", "not a dict", "missing column",
                                  "rating out of range", "bad stem"])
def test_bad_input_is_one_error_line_naming_the_file_exit_2_and_nothing_written(kind: str, imported: Path,
                                                                               tmp_path: Path) -> None:
    tree = tmp_path / "trials"
    shutil.copytree(MINI, tree)
    rel = _damage(tree, kind)
    fresh = tmp_path / "fresh"
    result = study("import", "tips2020", str(tree), "--data-dir", str(fresh), check=False)
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert result.returncode == 2 and len(errors) == 1 and "Traceback" not in result.stderr, result.stderr
    assert rel in errors[0] and "expected" in errors[0]
    assert not (fresh / "study.db").exists()
    # into a store that holds an import: refused as it was, even as a new attempt
    copy = tmp_path / "data"
    shutil.copytree(imported, copy)
    before = dump(copy)
    again = study("import", "tips2020", str(tree), "--data-dir", str(copy), "--reimport", check=False)
    assert again.returncode == 2 and rel in again.stderr and dump(copy) == before


def test_the_unpickler_allows_arrays_and_containers_only() -> None:
    data = {"observations": [np.arange(3.0)], "actions": (np.int64(1), [1, "a", None, 2.5])}
    assert loads(pickle.dumps(data, protocol=2))["actions"][1] == [1, "a", None, 2.5]
    for bad in (os.system, dataclasses.field, np.array([object()], dtype=object)):
        with pytest.raises(UnsafePickleError, match=r"^x\.pkl: refused"):
            loads(pickle.dumps(bad), "x.pkl")


def test_a_platform_store_is_not_imported_into(tmp_path: Path) -> None:
    v1 = ROOT / "tests" / "fixtures" / "store_v1" / "study.db"
    (tmp_path / "data").mkdir()
    shutil.copy(v1, tmp_path / "data" / "study.db")
    with pytest.raises(StoreError, match="holds a study run by this platform"):
        import_tips2020(MINI, tmp_path / "data")


# ------------------------------------------------------------------------------------------ the analysis


def test_analyze_an_imported_store_without_a_protocol_file(imported: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    study("analyze", "--data-dir", str(imported), "--out", str(out), "--skip-baselines")
    page = (out / "index.html").read_text()
    for heading in ("Data quality", "Paper vs data", "Table 5.1", "Runs outside the design"):
        assert heading in page
    t51 = pd.read_csv(out / "tables" / "table_5_1.csv")
    assert {"task", "condition", "n", "mental", "performance", "frustration"} <= set(t51.columns)
    assert t51.query("task == 'cartpole'")["n"].tolist() == [2, 2, 2, 2]  # one matched submission per set
    perf = pd.read_csv(out / "tables" / "performance.csv")
    assert {"task", "series", "n", "mean"} <= set(perf.columns)
    paper = pd.read_csv(out / "tables" / "paper_table_5_1.csv")
    cell = paper.query("task == 'cartpole' and condition == 'tips' and subscale == 'mental'").iloc[0]
    # the sheet's three CartPole submissions, the duplicate in: (3 + 3 + 2) / 3 / 10
    assert cell["paper"] == 0.29 and cell["n_all"] == 3 and cell["sheet_all"] == pytest.approx(8 / 30)
    assert cell["n_no_duplicates"] == 2 and cell["sheet_no_duplicates"] == pytest.approx(0.25)
    claims = pd.read_csv(out / "tables" / "paper_claims.csv")
    orders = claims[claims["claim"].str.contains("order of the experiments")]
    assert len(orders) and "agrees" in set(orders["verdict"])
    matches = pd.read_csv(out / "tables" / "dq_tlx_matches.csv")
    assert matches["status"].tolist() == ["matched", "duplicate", "matched", "unmatched", "matched"]
    assert "No steps of training episodes" in page


def test_bc_and_gail_are_retrained_from_the_imported_teleoperation_steps(imported: Path, tmp_path: Path) -> None:
    protocol = stored_protocol(imported)
    settings = dataclasses.replace(BaselineSettings.from_protocol(protocol), bc_epochs=3,
                                   gail_timesteps={"cartpole": 256, "reacher": 256},
                                   gail=GAILConfig(n_steps=128, n_epochs=1, disc_steps=2))
    frame = compute_baselines(protocol, load_tables(imported), tmp_path / "cache", workers=0, settings=settings)
    rows = frame.set_index(["participant", "task", "method"])
    # CartPole's recordings skip steps: all of a run's steps; Reacher's split into episodes: the successful ones
    assert rows.loc[(1, "cartpole", "bc"), "status"] == "ok"
    assert rows.loc[(1, "cartpole", "bc"), "data_selection"] == WHOLE_RECORDING
    assert rows.loc[(1, "reacher", "bc"), "status"] == "ok"
    assert rows.loc[(1, "reacher", "bc"), "data_selection"] == SUCCESSFUL
    # Reacher action teleoperation: returns -60, -45, -40; at least 40 % of [-100, 0] is >= -60: all three
    assert rows.loc[(1, "reacher", "bc"), "n_episodes_action"] == 3
    assert np.isfinite(rows.loc[(1, "reacher", "gail"), "return_mean"])


def test_matching_by_time_is_one_submission_per_set_and_says_when_it_cannot_tell() -> None:
    from datetime import datetime, timedelta, timezone

    from study.importers.tips2020_tlx import Submission, match

    t0 = datetime(2020, 4, 10, 12, 0, tzinfo=timezone.utc)

    def sub(row: int, minutes: float, task: str = "cartpole", answers: tuple = (1,) * 24) -> Submission:
        return Submission(row, row + 1, "", t0 + timedelta(minutes=minutes), task, answers)

    last_runs = {(1, "cartpole"): t0, (2, "cartpole"): t0 + timedelta(minutes=20), (3, "reacher"): t0}
    subs = [sub(1, 10), sub(2, 25, answers=(2,) * 24), sub(3, 30, answers=(3,) * 24), sub(4, 5, "reacher"),
            sub(5, -45, "reacher", (4,) * 24)]
    match(subs, last_runs)
    # 1 and 2 fit both CartPole sets; the smallest total gap gives 1 -> set 1 (10 min), 2 -> set 2 (5 min);
    # 3 fits both too, but both are taken by closer submissions
    assert [(s.status, s.set) for s in subs[:3]] == [("matched", (1, "cartpole")), ("matched", (2, "cartpole")),
                                                     ("unmatched", None)]
    assert subs[3].status == "matched" and subs[3].gap_minutes == 5.0
    assert subs[4].status == "unmatched" and subs[4].candidates == []  # 45 min before the run started
    # one submission, two free sets in its window: it could belong to either
    lone = [sub(1, 25)]
    match(lone, {(1, "cartpole"): t0, (2, "cartpole"): t0 + timedelta(minutes=20)})
    assert lone[0].status == "ambiguous" and lone[0].set == (2, "cartpole")


def test_the_source_commit_is_recorded_when_the_folder_is_in_a_git_checkout(tmp_path: Path) -> None:
    repo = tmp_path / "repo"
    shutil.copytree(MINI, repo / "Human_Trials")
    git = ["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@example.org"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-qm", "trials"], check=True)
    head = subprocess.run([*git, "rev-parse", "HEAD"], check=True, capture_output=True, text=True).stdout.strip()
    import_tips2020(repo / "Human_Trials", tmp_path / "data")
    assert load_tables(tmp_path / "data", include_steps=False)["imports"]["source_git_commit"].tolist() == [head]
    plain = tmp_path / "plain"
    shutil.copytree(MINI, plain)
    import_tips2020(plain, tmp_path / "data2")
    assert load_tables(tmp_path / "data2", include_steps=False)["imports"]["source_git_commit"].isna().all()
