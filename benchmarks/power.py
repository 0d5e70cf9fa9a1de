"""`study power` on a protocol: its throughput, and the power of every test at the protocol's own design.

Runs the real CLI (``study power --n N1,N2,... --studies S``) into a temporary pool and report folder
(or ``--keep``), then prints

1. the throughput: simulated sets per second of the pool, and simulated studies analysed per second;
2. per task and test, the power [Clopper-Pearson 95 % CI] at the task's own N in the protocol
   (the paper's design for tips-corl2020: CartPole 8, Reacher 8, LunarLander 6).

    python -m benchmarks.power [--protocol protocols/tips-corl2020.yaml] [--n 6,8] [--studies 100]
                               [--workers 2] [--executor process]

No bar: the power is a property of the simulated participants, not of the code. Timings depend on
the machine (and on whatever else runs on it).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from benchmarks import common
from study.protocol import load_protocol

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--protocol", type=Path, default=ROOT / "protocols" / "tips-corl2020.yaml")
    parser.add_argument("--n", default="6,8")
    parser.add_argument("--studies", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--executor", default="process")
    parser.add_argument("--keep", type=Path, help="keep the pool and the report folder under this folder")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("power.json"))
    args = parser.parse_args()
    protocol = load_protocol(args.protocol)
    design = {g.task: g.size for g in protocol.tasks}
    missing = sorted({n for n in design.values()} - {int(n) for n in args.n.split(",")})
    if missing:
        print(f"--n {args.n} leaves out the design's sizes {missing}; add them", file=sys.stderr)
        return 2
    base = args.keep or Path(tempfile.mkdtemp(prefix="study-power-"))
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1", **common.LOOPBACK)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "study_cli", "power", "--protocol", str(args.protocol), "--data-dir",
                    str(base / "pool"), "--out", str(base / "report"), "--n", args.n, "--studies", str(args.studies),
                    "--workers", str(args.workers), "--executor", args.executor], cwd=ROOT, env=env, check=True,
                   stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    info = json.loads((base / "report" / "power.json").read_text())
    table = pd.read_csv(base / "report" / "tables" / "power.csv")
    at_design = table[table["n"] == table["task"].map(design)]
    sets_per_s = info["pool_sets"] / info["pool_seconds_this_run"]
    studies_per_s = info["studies_analysed_this_run"] / info["analysis_seconds_this_run"]
    print(common.table(["what", "value"], [
        ["pool", f"{info['pool_sets']} sets ({info['pool_sets_per_task']} per task) in "
                 f"{info['pool_seconds_this_run']:.0f} s: {sets_per_s:.3f} sets/s"],
        ["studies", f"{info['studies_analysed_this_run']} ({args.studies} per size x sizes {args.n}) in "
                    f"{info['analysis_seconds_this_run']:.0f} s: {studies_per_s:.2f} studies/s"],
        ["whole `study power`", f"{wall:.0f} s on {args.workers} {args.executor} workers"]]))
    print()
    rows = [[r.task, r.n, r.analysis, r.measure, r.test, r.comparison,
             f"{r.power:.2f} [{r.ci_low:.2f}, {r.ci_high:.2f}]", f"{r.computed}/{r.studies}"]
            for r in at_design.itertuples()]
    print(common.table(["task", "N", "analysis", "measure", "test", "comparison", "power [95% CI]",
                        "computed"], rows))
    common.write_json(args.out, {"protocol": str(args.protocol), "n": args.n, "studies": args.studies,
                                 "workers": args.workers, "executor": args.executor, "wall_seconds": wall,
                                 "sets_per_second": sets_per_s, "studies_per_second": studies_per_s,
                                 "power": info, "at_design": at_design.to_dict("records")})
    return 0


if __name__ == "__main__":
    sys.exit(main())
