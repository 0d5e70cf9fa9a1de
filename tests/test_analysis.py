"""`study analyze` / `study figures` through the real CLI, on a small study simulated by the real CLI."""

from __future__ import annotations

import hashlib
import html
import os
import re
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml
from helpers import demo_data

from analysis import metrics
from analysis.load import load_study
from study.store import Store

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "protocols" / "demo.yaml"
HOSTILE = "Teach <script>alert('x')</script> & co"
SECTIONS = ["overview", "completeness", "design", "performance", "learning", "workload", "baselines", "statistics",
            "methods", "appendix"]
FIGURES = ["performance", "learning_curves", "feedback_rate", "tlx"]
TABLES = ["table_5_1", "performance", "statistics", "completeness", "plan", "balance", "baselines", "participants",
          "episodes", "learning_curves"]


def study(*args: str, check: bool = True, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", COLUMNS="200")
    result = subprocess.run([sys.executable, "-m", "study_cli", *args], cwd=cwd, env=env, capture_output=True,
                            text=True, timeout=900)
    if check and result.returncode != 0:
        raise AssertionError(f"study {' '.join(args)} exited {result.returncode}:\n{result.stderr}")
    return result


def write_protocol(path: Path, participants: int = 4, episodes: int = 3, **changes: object) -> Path:
    """demo.yaml with one CartPole group, fewer episodes, and hostile text where participants-facing text goes."""
    data = demo_data()
    data["name"] = "tiny-analysis"
    data["description"] = "Analysis <b>test</b> & co"
    data["tasks"] = [{"task": "cartpole", "participants": participants}]
    data["episodes"] = {"max_per_condition": episodes, "evaluation_rollouts": 2, "practice": 1}
    for c in data["conditions"]:
        if c["id"] == "tips":
            c["label"] = HOSTILE
    data.update(changes)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="session")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(protocol, data dir) of 4 simulated CartPole participants x 3 episodes, made by `study simulate`."""
    root = tmp_path_factory.mktemp("analysis-study")
    protocol = write_protocol(root / "tiny.yaml")
    data = root / "data"
    study("simulate", "--protocol", str(protocol), "--data-dir", str(data), "--workers", "2")
    return protocol, data


@pytest.fixture(scope="session")
def report(simulated: tuple[Path, Path],
           tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess]:
    protocol, data = simulated
    out = tmp_path_factory.mktemp("analysis-report") / "report"
    result = study("analyze", "--protocol", str(protocol), "--data-dir", str(data), "--out", str(out),
                   "--skip-baselines")
    return out, result


def visible_text(page: str) -> str:
    """The text a reader sees (figure text included), without markup, styles and attribute values."""
    page = re.sub(r"<style.*?</style>", " ", page, flags=re.S)
    return html.unescape(re.sub(r"<[^>]+>", " ", page))


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_the_report_has_every_section_figure_and_table_and_no_nan(report) -> None:
    out, result = report
    index = out / "index.html"
    assert result.stdout.strip().splitlines()[-1] == str(index)
    assert "running the statistics" in result.stderr and "drawing the figures" in result.stderr
    page = index.read_text()
    for section in SECTIONS:
        assert f'<section id="{section}"' in page, section
    for stem in FIGURES:
        assert f'id="figure-{stem}"' in page
        for fmt in ("svg", "pdf", "png"):
            assert (out / "figures" / f"{stem}.{fmt}").stat().st_size > 1000, (stem, fmt)
    svgs = re.findall(r"<svg\b[^>]*>\s*<title id=\"[^\"]+\">([^<]+)</title>", page)
    assert len(svgs) == len(FIGURES) and all(len(alt) > 20 for alt in svgs)
    assert page.count('role="img"') == len(FIGURES)
    for name in TABLES:
        assert (out / "tables" / f"{name}.csv").exists() and (out / "tables" / f"{name}.html").exists(), name
    assert 'id="table-table_5_1"' in page and re.search(r'<th scope="col"[^>]*>1-Performance</th>', page)
    assert '<th scope="row">' in page
    # self-contained: no external stylesheet, script, font or image
    assert not re.search(r"<(link|script|img|iframe)\b", page)
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page) and "@import" not in page
    ids = re.findall(r'\bid="([^"]+)"', page)
    assert len(ids) == len(set(ids)), "duplicate ids across the inline figures"
    text = visible_text(page)
    assert not re.search(r"\bnan\b", text, re.I)
    for table in (out / "tables").iterdir():
        assert not re.search(r"\bnan\b", visible_text(table.read_text()), re.I), table.name
    # the numbers in APA style, and the paper's analyses are there
    p_value = r"p (= 1\.000|[=<] \.\d{3})"  # no leading zero below 1
    assert re.search(r"χ²\(3\) = \d+\.\d\d, " + p_value, text)
    assert re.search(r"T = \d+\.\d, " + p_value, text)
    for words in ("Friedman", "Wilcoxon", "rank-biserial", "Holm", "repeated-measures ANOVA", "mixed model",
                  "Order effects", "carried forward", "TIPS vs D-COACH", "Only each participant's latest attempt",
                  "left out (--skip-baselines)", "williams", "Protocol hash"):
        assert words in text, words
    stats = pd.read_csv(out / "tables" / "statistics.csv")
    assert {"n", "statistic", "p", "p_adj", "effect", "ci_low", "ci_high", "note"} <= set(stats.columns)
    assert stats["p"].notna().sum() > 10 and stats["p_adj"].notna().sum() > 10


def test_every_statistic_names_its_method_and_none_is_reported_twice(report) -> None:
    out, _ = report
    stats = pd.read_csv(out / "tables" / "statistics.csv")
    done = stats[stats["p"].notna()]
    assert done["method"].notna().all() and (done["method"].str.len() > 5).all()
    small = done[done["test"].isin(["Friedman", "Wilcoxon signed-rank", "sign-flip permutation"])]
    assert len(small) > 10 and small["method"].str.startswith(("exact", "Monte Carlo")).all()
    assert (stats.loc[stats["test"] == "linear mixed model", "exploratory"]).all()
    mixed = done[done["test"] == "linear mixed model"]
    assert mixed["optimizer"].isin(["lbfgs", "bfgs", "powell", "ols"]).all() and mixed["converged"].notna().all()
    keys = stats[["task", "measure", "test", "comparison"]].apply(tuple, axis=1)
    assert not keys.duplicated().any()
    families = stats[stats["family_size"] > 1].groupby("family")
    assert (families["family_size"].first() == families.size()).all()  # every planned test is in its family
    # the TIPS vs D-COACH raw-TLX test is in the raw-TLX family, and the text quotes its Holm p
    raw = done[(done["measure"] == "raw_tlx") & (done["comparison"] == "TIPS (S) vs D-COACH (A)")
               & (done["test"] == "Wilcoxon signed-rank")]
    assert len(raw) == 1 and raw["family_size"].iloc[0] == 6


def test_the_text_says_what_the_tests_can_show_and_that_the_participants_were_simulated(report) -> None:
    out, _ = report
    page = (out / "index.html").read_text()
    start = page.index('id="methods"')
    methods = visible_text(page[start:page.index("</section>", start)])
    method_part, results_part = methods.split("Results", 1)[0], methods.rsplit("Results", 1)[1]
    for part in (method_part, results_part):
        assert "All 4 participants were simulated" in part
    # the demo's teachers: the calibrated profile, named with the people it was fitted on
    assert "Their teachers came from the profile calibrated-2020.yaml, fitted by study calibrate" in method_part
    assert "cartpole 5, reacher 4, lunarlander 2" in method_part and "was never fitted" in method_part
    assert "the smallest achievable p is" in method_part and ".125 for a Wilcoxon test of N = 4 pairs" in method_part
    assert "no evidence of a difference (N = 4" in results_part
    assert "no significant" not in methods and "did not differ significantly" not in methods
    assert "Kendall's W" in methods and "statistic T" in methods


def test_the_methods_name_the_oracle_profile_as_not_calibrated(tmp_path: Path) -> None:
    from analysis.report_text import profile_sentence
    from benchmarks.common import with_profile
    from study.protocol import load_protocol

    oracle = load_protocol(with_profile(write_protocol(tmp_path / "p.yaml"), "oracle", tmp_path / "oracle"))
    assert profile_sentence(oracle).startswith("Their teachers were the platform's oracle profile")
    assert "not calibrated on people" in profile_sentence(oracle)


def test_tables_keep_their_columns_and_one_condition_order(report) -> None:
    out, _ = report
    tables = out / "tables"
    t51 = pd.read_csv(tables / "table_5_1.csv")
    assert list(t51.columns[:4]) == ["task", "condition", "name", "n"] and set(metrics.SUBSCALE_TITLES) <= set(t51)
    perf = pd.read_csv(tables / "performance.csv")
    assert list(perf.columns[:9]) == ["task", "series", "name", "n", "mean", "sd", "median", "min", "max"]
    assert {"last_k_mean", "best_mean"} <= set(perf.columns)
    learners = perf[perf["series"].isin(["tips", "dcoach"])]
    assert learners["last_k_mean"].notna().all()
    assert perf.loc[~perf.index.isin(learners.index), "best_mean"].isna().all()
    assert list(perf["series"]) == list(t51["condition"])  # one order (no baselines in this report)
    for name in ("episodes", "participants"):
        positions = pd.read_csv(tables / f"{name}.csv")["position"]
        assert sorted(positions.unique()) == [1, 2, 3, 4], name
    band = pd.read_csv(tables / "learning_curves.csv")
    assert band["high"].max() <= 1.0 and band["low"].min() >= 0.0  # CartPole returns lie in [0, 200]


def test_participant_typed_text_is_escaped(report) -> None:
    out, _ = report
    page = (out / "index.html").read_text()
    assert "<script>" not in page and "<b>test</b>" not in page
    assert "&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt; &amp; co" in page
    assert HOSTILE in visible_text(page)


def test_the_analysis_never_writes_into_the_store(simulated, tmp_path: Path) -> None:
    protocol, data = simulated
    before = {p.name: digest(p) for p in data.glob("study.db*") if p.stat().st_size}
    study("analyze", "--protocol", str(protocol), "--data-dir", str(data), "--out", str(tmp_path / "r"),
          "--skip-baselines")
    after = {p.name: digest(p) for p in data.glob("study.db*") if p.stat().st_size}
    assert before == after


def test_metrics_of_the_simulated_study(simulated) -> None:
    protocol, data_dir = simulated
    data = load_study(data_dir)
    episodes = metrics.episode_metrics(data)
    assert len(episodes) == 4 * 4 * 3 and not (episodes["condition"] == "__practice__").any()
    assert episodes["normalised_return"].between(0, 1).all()  # CartPole returns lie in its range
    assert episodes["normalised_return"].tolist() == pytest.approx((episodes["return"] / 200).tolist())
    summary = metrics.condition_summary(data, episodes)
    learning = summary[summary["method"].isin(["tips", "dcoach"])]
    assert learning["performance"].tolist() == learning["final_eval_normalised"].tolist()
    teleop = summary[~summary["method"].isin(["tips", "dcoach"])]
    assert teleop["performance"].tolist() == teleop["mean_normalised"].tolist()
    tlx = metrics.tlx_scores(data)
    assert len(tlx) == 16 and tlx["raw_tlx"].tolist() == pytest.approx(
        (tlx[["mental", "physical", "temporal", "performance", "effort", "frustration"]].mean(axis=1) * 100).tolist())
    assert tlx["weighted_tlx"].isna().all()  # the protocol did not ask the pairwise comparisons


def test_stopped_runs_are_carried_forward_in_the_learning_curves() -> None:
    rows = [{"participant": 1, "task": "cartpole", "condition": "tips", "method": "tips", "episode": k,
             "eval_normalised": v} for k, v in ((1, 0.2), (2, 0.6))]
    rows += [{"participant": 2, "task": "cartpole", "condition": "tips", "method": "tips", "episode": k,
              "eval_normalised": 0.1 * k} for k in (1, 2, 3, 4)]
    curves = metrics.learning_curves(pd.DataFrame(rows))
    one = curves[curves["participant"] == 1]
    assert one["episode"].tolist() == [1, 2, 3, 4] and one["value"].tolist() == [0.2, 0.6, 0.6, 0.6]
    assert one["padded"].tolist() == [False, False, True, True]
    assert not curves.loc[curves["participant"] == 2, "padded"].any()


def _drop(db: sqlite3.Connection, where: str, params: tuple) -> None:
    ids = [r[0] for r in db.execute(f"SELECT id FROM episodes WHERE {where}", params)]
    marks = ",".join("?" * len(ids))
    db.execute(f"DELETE FROM steps WHERE episode_id IN ({marks})", ids)
    db.execute(f"DELETE FROM evaluations WHERE episode_id IN ({marks})", ids)
    db.execute(f"DELETE FROM episodes WHERE id IN ({marks})", ids)


def test_a_missing_participant_and_condition_are_named_and_the_report_still_made(simulated, tmp_path: Path) -> None:
    protocol, data = simulated
    copy = tmp_path / "data"
    shutil.copytree(data, copy)
    db = sqlite3.connect(copy / "study.db")
    # participant 4 never came; participant 3 stopped before their last condition
    _drop(db, "participant = 4", ())
    for table in ("conditions", "questionnaires", "sessions", "attempts", "participants"):
        db.execute(f"DELETE FROM {table} WHERE participant = 4")
    last = db.execute("SELECT condition FROM conditions WHERE participant = 3 ORDER BY position DESC").fetchone()[0]
    _drop(db, "participant = 3 AND condition = ?", (last,))
    db.execute("DELETE FROM conditions WHERE participant = 3 AND condition = ?", (last,))
    db.execute("DELETE FROM questionnaires WHERE participant = 3 AND condition = ?", (last,))
    db.execute("UPDATE attempts SET status = 'running' WHERE participant = 3")
    db.commit()
    db.close()
    out = tmp_path / "report"
    result = study("analyze", "--protocol", str(protocol), "--data-dir", str(copy), "--out", str(out),
                   "--skip-baselines")
    text = visible_text((out / "index.html").read_text())
    assert "sets without any data: 4 (cartpole)" in text
    assert f"participant 3 (cartpole): no data for {last}" in text
    assert not re.search(r"\bnan\b", text, re.I)
    assert "N = 2 participants with complete data; this test needs at least 3" in text
    assert result.stdout.strip().endswith("index.html")


def test_several_protocol_versions_and_earlier_attempts_are_reported(simulated, tmp_path: Path) -> None:
    protocol, data = simulated
    copy = tmp_path / "data"
    shutil.copytree(data, copy)
    changed = write_protocol(tmp_path / "changed.yaml", description="a changed description")
    study("run", "--participant", "2", "--simulated", "--protocol", str(changed), "--data-dir", str(copy), "--redo",
          "--allow-protocol-change", "--max-episodes", "1")
    out = tmp_path / "report"
    study("analyze", "--protocol", str(protocol), "--data-dir", str(copy), "--out", str(out), "--skip-baselines")
    text = visible_text((out / "index.html").read_text())
    assert "the sessions used 2 protocol versions" in text
    assert "differs from the version the latest sessions used" in text
    assert "Sets 2 (cartpole) have earlier attempts" in text
    assert "a changed description" in text  # the stored version of the latest session is the one analysed


@pytest.mark.parametrize("command", ["analyze", "figures"])
def test_a_report_inside_the_data_directory_is_refused_and_the_store_untouched(simulated, tmp_path: Path,
                                                                             command: str) -> None:
    protocol, data = simulated
    copy = tmp_path / "data"
    shutil.copytree(data, copy)
    before = {p.relative_to(copy): p.read_bytes() for p in copy.rglob("*") if p.is_file()}
    result = study(command, "--protocol", str(protocol), "--data-dir", str(copy), "--out", str(copy / "report"),
                   check=False)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "--out" in errors[0] and str(copy) in errors[0]
    assert {p.relative_to(copy): p.read_bytes() for p in copy.rglob("*") if p.is_file()} == before


@pytest.mark.parametrize("damage", ["garbage", "not-a-study", "empty", "missing"])
def test_a_corrupted_or_empty_store_is_one_clear_error_and_exit_2(damage: str, tmp_path: Path) -> None:
    data = tmp_path / "data"
    data.mkdir()
    if damage == "garbage":
        (data / "study.db").write_bytes(b"this is not a database " * 1000)
    elif damage == "not-a-study":
        sqlite3.connect(data / "study.db").execute("CREATE TABLE x (a)").connection.close()
    elif damage == "empty":
        Store(data).close()
    else:
        data = tmp_path / "nowhere"
    result = study("analyze", "--data-dir", str(data), "--out", str(tmp_path / "r"), "--skip-baselines", check=False)
    assert result.returncode == 2, result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "Traceback" not in result.stderr
    assert str(data) in errors[0] or "study.db" in errors[0]
    assert not (tmp_path / "r" / "index.html").exists()


def test_figures_command_writes_paper_figures_in_the_formats_asked(simulated, tmp_path: Path) -> None:
    protocol, data = simulated
    out = tmp_path / "figs"
    result = study("figures", "--protocol", str(protocol), "--data-dir", str(data), "--out", str(out),
                   "--format", "pdf,png")
    written = sorted(p.name for p in (out / "figures").iterdir())
    assert written == sorted(f"{s}.{f}" for s in FIGURES for f in ("pdf", "png"))
    assert all(line.endswith((".pdf", ".png")) for line in result.stdout.split())
    from PIL import Image

    with Image.open(out / "figures" / "performance.png") as im:
        assert im.size[0] == 1050  # 3.5 in at 300 dpi: one column of a two-column paper
    bad = study("figures", "--protocol", str(protocol), "--data-dir", str(data), "--format", "pdf,jpg", check=False)
    assert bad.returncode == 2 and "expected a comma-separated list" in bad.stderr


def test_analyze_with_baselines(simulated, tmp_path: Path) -> None:
    protocol, data = simulated
    out = tmp_path / "report"
    study("analyze", "--protocol", str(protocol), "--data-dir", str(data), "--out", str(out), "--workers", "2")
    frame = pd.read_csv(out / "tables" / "baselines.csv")
    assert set(frame["method"]) == {"bc", "gail"} and set(frame["participant"]) == {1, 2, 3, 4}
    page = (out / "index.html").read_text()
    text = visible_text(page)
    assert not re.search(r"\bnan\b", text, re.I)
    ok = frame[frame["status"] == "ok"]
    if len(ok):
        assert "BC*" in visible_text(page[page.index('id="figure-performance"'):page.index("</figure>")])
    for r in frame[frame["status"] != "ok"].itertuples():
        assert f"participant {r.participant}" in text and str(r.status) in text
    assert (out / "cache").is_dir()
