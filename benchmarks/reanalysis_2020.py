"""The reanalysis of the 2020 human trials: import and analysis times, and the tables they give.

    python -m benchmarks.reanalysis_2020 [--source ../shared/legacy-2020] [--keep DIR]

Runs the real commands on the real data: `study import tips2020 SOURCE --data-dir TMP` and
`study analyze --data-dir TMP --skip-baselines` (no protocol file: the stored one), each timed end
to end (interpreter start and imports included). Bars: import under 60 s, analysis under 30 s.
Then prints, as Markdown, the report's data-quality and paper-vs-data tables, and writes
benchmarks/reanalysis_2020.json.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from benchmarks import common

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
IMPORT_GOAL_S = 60.0
ANALYZE_GOAL_S = 30.0
TABLES = {
    "dq_sets": ["task_name", "sets", "planned", "paper", "participants"],
    "dq_episodes": ["task_name", "condition", "sets", "episodes_min", "episodes_median", "episodes_max",
                    "with_return", "with_rollouts", "with_feedback_rate", "with_steps", "episodes"],
    "dq_tlx_matches": ["row", "submitted", "task_name", "status", "set", "gap_minutes", "duplicate_of", "candidates"],
    "dq_outside": ["participant", "task_name", "condition", "role", "source", "episodes"],
    "paper_table_5_1": ["task", "condition", "subscale", "paper", "sheet_all", "n_all", "sheet_no_duplicates",
                        "n_no_duplicates", "sets", "n_sets"],
    "paper_claims": ["id", "claim", "data", "test", "verdict"],
    "paper_orders": ["task_name", "participant", "order", "same_as"],
    "paper_bc": ["task_name", "participant", "tips", "bc_2020", "bc_2020_state", "bc_2020_action", "bc_star",
                 "gail_star"],
}


def run(args: list[str]) -> tuple[float, str]:
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", COLUMNS="200")
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "study_cli", *args], cwd=ROOT, env=env, capture_output=True,
                          text=True, check=True)
    return time.perf_counter() - t0, done.stdout


def markdown(frame: pd.DataFrame, columns: list[str]) -> str:
    def cell(v: object) -> str:
        if isinstance(v, float):
            return "–" if pd.isna(v) else f"{v:.3f}".rstrip("0").rstrip(".") if abs(v) < 1000 else f"{v:.0f}"
        return str(v).replace("|", "/")

    cols = [c for c in columns if c in frame.columns]
    return common.table(cols, [[cell(r[c]) for c in cols] for _, r in frame.iterrows()])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", type=Path, default=common.legacy_2020())
    parser.add_argument("--keep", type=Path, help="copy the store and the report here")
    args = parser.parse_args(argv)
    if not args.source.is_dir():
        print(f"no 2020 data at {args.source}; pass --source")
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        data, report = Path(tmp) / "data", Path(tmp) / "report"
        import_s, import_out = run(["import", "tips2020", str(args.source), "--data-dir", str(data)])
        analyze_s, _ = run(["analyze", "--data-dir", str(data), "--out", str(report), "--skip-baselines"])
        tables = {name: pd.read_csv(report / "tables" / f"{name}.csv") for name in TABLES}
        if args.keep:
            shutil.copytree(data, args.keep / "data", dirs_exist_ok=True)
            shutil.copytree(report, args.keep / "report", dirs_exist_ok=True)
    print(f"2020 data: {args.source}\n")
    print(import_out.strip().splitlines()[0] + "\n")
    print(common.table(["command", "seconds (end to end)", "goal"], [
        ["study import tips2020", f"{import_s:.1f}", f"< {IMPORT_GOAL_S:g}"],
        ["study analyze --skip-baselines", f"{analyze_s:.1f}", f"< {ANALYZE_GOAL_S:g}"]]))
    for name, columns in TABLES.items():
        print(f"\n### {name}\n")
        print(markdown(tables[name], columns))
    bars = [common.Bar(f"import under {IMPORT_GOAL_S:g} s ({import_s:.1f} s)", import_s < IMPORT_GOAL_S),
            common.Bar(f"analyze --skip-baselines under {ANALYZE_GOAL_S:g} s ({analyze_s:.1f} s)",
                       analyze_s < ANALYZE_GOAL_S)]
    common.write_json(HERE / "reanalysis_2020.json", {
        "source": str(args.source), "import_seconds": import_s, "analyze_seconds": analyze_s,
        "bars": {b.text: b.met for b in bars}})
    return common.exit_code(bars)


if __name__ == "__main__":
    sys.exit(main())
