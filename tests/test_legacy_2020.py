"""The importer and the reanalysis on the real 2020 data (../shared/legacy-2020), where that folder is.

Only what holds for any subset of the participants is checked: every file accounted for, every run
and episode the files hold, the questionnaire duplicates and matches, the report. Elsewhere the
test is skipped, saying where it looked.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pandas as pd
import pytest

from study.importers.legacy_logs import read_table
from study.importers.tips2020 import import_tips2020
from study.importers.tips2020_tlx import EARLIEST, LATEST
from study.tables import load_tables

ROOT = Path(__file__).resolve().parents[1]
CANDIDATES = [Path(p) for p in filter(None, [os.environ.get("TIPS_LEGACY_2020")])] + [
    ROOT.parent / "shared" / "legacy-2020", ROOT.parents[1] / "shared" / "legacy-2020"]


def legacy_folder() -> Path:
    for path in CANDIDATES:
        if (path / "Participant Task Load Questionnaire.csv").exists():
            return path
    pytest.skip("the real 2020 data are not here: no legacy-2020 folder in "
                + ", ".join(str(p) for p in CANDIDATES) + " (set TIPS_LEGACY_2020 to point at it)")


@pytest.fixture(scope="module")
def imported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    source = legacy_folder()
    data = tmp_path_factory.mktemp("legacy") / "data"
    import_tips2020(source, data)
    return source, data


def test_every_file_run_and_episode_of_the_2020_data_is_imported(imported: tuple[Path, Path]) -> None:
    source, data = imported
    t = load_tables(data, include_steps=False)
    files = t["import_files"]
    assert sorted(files["path"]) == sorted(p.relative_to(source).as_posix() for p in source.rglob("*") if p.is_file())
    assert set(files["status"]) <= {"imported", "skipped"} and (files["reason"].str.len() > 0).all()
    folders = {(int(p.parts[-4][1:]), p.parts[-2]) for p in source.glob("P*/*/*/*")
               if p.parts[-3] in ("TeleOp_Actions", "TeleOp_States", "DCOACH", "TIPS", "TIPS_InitPolicy")}
    tasks = {"lunarlandercont": "lunarlander"}
    assert set(zip(t["participants"]["participant"], t["participants"]["task"], strict=True)) == {
        (p, tasks.get(k, k)) for p, k in folders}
    runs = t["runs"].set_index("source")
    for csv in (c for c in source.glob("P*/*/*/*_0.csv") if "_rwd_" not in c.name):
        rel = csv.relative_to(source).as_posix()[:-len(".csv")]
        expected = len(read_table(csv, rel, ["iteration", "average_reward"]))
        assert runs.loc[rel, "episodes"] == expected, rel
    episodes = t["episodes"].groupby(["participant", "task", "condition"]).size()
    assert (episodes <= 50).all()


def test_questionnaire_duplicates_and_matches(imported: tuple[Path, Path]) -> None:
    _, data = imported
    subs = load_tables(data, include_steps=False)["tlx_submissions"]
    answers = Counter(zip(subs["task"], subs["answers"], strict=True))
    assert (subs["duplicate_of"].notna()).sum() == sum(n - 1 for n in answers.values())
    matched = subs[subs["status"] == "matched"]
    assert matched.groupby(["participant", "task"]).size().max() == 1  # one submission per set
    window = (EARLIEST.total_seconds() / 60, LATEST.total_seconds() / 60)
    assert matched["gap_minutes"].between(*window).all()


def test_the_reanalysis_report(imported: tuple[Path, Path], tmp_path: Path) -> None:
    _, data = imported
    out = tmp_path / "report"
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1")
    subprocess.run([sys.executable, "-m", "study_cli", "analyze", "--data-dir", str(data), "--out", str(out),
                    "--skip-baselines"], cwd=ROOT, env=env, check=True, capture_output=True, timeout=600)
    claims = pd.read_csv(out / "tables" / "paper_claims.csv")
    assert {"claim", "data", "test", "verdict"} <= set(claims.columns) and len(claims) >= 20
    # the sheet is the whole one: the thesis' CartPole row is its seven CartPole submissions, the duplicate in
    cartpole = claims[claims["claim"].str.startswith("Table 5.1, CartPole")]
    assert cartpole["verdict"].tolist() == ["agrees"]
    for name in ("dq_sets", "dq_tlx_matches", "dq_episodes", "paper_table_5_1", "paper_orders", "table_5_1",
                 "performance"):
        assert (out / "tables" / f"{name}.csv").exists()
