"""How long `study analyze --skip-baselines` takes, phase by phase. Goal: under 10 s on the full study.

The study analysed is one of:

    python -m benchmarks.analysis_speed --data-dir DIR [--protocol P]     an existing (simulated) study
    python -m benchmarks.analysis_speed --protocol protocols/demo.yaml --simulate
                                  simulate it first with `study simulate` (demo: about 2 minutes)
    python -m benchmarks.analysis_speed --synthetic [--protocol protocols/tips-corl2020.yaml]
                                  a synthetic store of the protocol's full size, written through
                                  study.store in seconds: every participant, condition and episode
                                  (50 per condition, some stopped early), evaluations and NASA-TLX;
                                  steps only with --synthetic-steps (the skip-baselines analysis
                                  never reads them). Numbers are drawn, not learnt.

Simulating protocols/tips-corl2020.yaml itself takes tens of minutes here; with its data in
data/tips-corl2020 (or --data-dir) it is the default. Prints a Markdown table of the phases (load,
metrics, stats, figures, render), then the end-to-end time of the real command (imports included),
and writes benchmarks/analysis_speed.json.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks import common

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
GOAL_S = 10.0
PHASES = ("load", "metrics", "stats", "figures", "render")


def study_cli(*args: str) -> float:
    """Run `study ARGS` (python -m study_cli) and return its wall time in seconds."""
    env = dict(os.environ, MUJOCO_GL="egl", OMP_NUM_THREADS="1")
    start = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "study_cli", *args], cwd=ROOT, env=env, capture_output=True,
                            text=True)
    if result.returncode != 0:
        sys.exit(f"study {' '.join(args)} exited {result.returncode}:\n{result.stderr}")
    return time.perf_counter() - start


def synthetic_store(protocol_path: Path, data_dir: Path, with_steps: bool, seed: int = 0) -> None:
    """A full-size study of ``protocol_path`` in ``data_dir``, written through study.store.Store."""
    from study import design
    from study.protocol import load_protocol
    from study.store import EpisodeKey, Store
    from study.tlx import PAIR_KEYS, SUBSCALE_IDS

    protocol = load_protocol(protocol_path)
    rng = np.random.default_rng(seed)
    store = Store(data_dir)
    store.record_protocol(protocol.name, protocol.hash(), protocol.source_text, protocol.canonical())
    max_eps = protocol.episodes.max_per_condition
    tlx = protocol.questionnaire.tlx
    top = {"raw10": 10, "tlx100": 100}[tlx.scale]
    for pid, tname in protocol.sets():
        a = design.assign(protocol, pid, tname)
        task = protocol.make_task(pid, tname)
        lo, hi = task.return_range
        store.ensure_participant(pid, a.task, a.sequence_index, a.conditions, a.seed)
        attempt = store.new_attempt(pid, tname, simulated=True)
        session = store.begin_session(pid, tname, attempt, protocol.hash(), "synthetic", None, True, max_eps)
        skill = rng.uniform(0.2, 0.8)
        for position, cid in enumerate(a.conditions):
            cond = protocol.condition(cid)
            store.begin_condition(pid, tname, attempt, cid, position, cond.method, cond.space)
            learns = cond.method in ("tips", "dcoach")
            n = max_eps if rng.random() < 0.6 else int(rng.integers(max_eps // 3, max_eps))
            for k in range(n):
                level = skill + (1 - skill) * (1 - np.exp(-k / 8)) if learns else skill
                ret = lo + (hi - lo) * float(np.clip(level + rng.normal(0, 0.1), -0.2, 1.0))
                length = int(rng.integers(task.max_steps // 4, task.max_steps + 1))
                eid = store.begin_episode(EpisodeKey(pid, tname, attempt, cid, k), design.episode_seed(a.seed, k),
                                          False, session)
                if with_steps:
                    for t in range(length):
                        store.add_step(eid, t, np.zeros(task.obs_dim), np.zeros(task.action_dim), None,
                                       ret / length, False, t == length - 1, False, 0.0)
                seeds = design.evaluation_seeds(a.seed, protocol.episodes.evaluation_rollouts)
                evaluation = (seeds, [ret + float(rng.normal(0, 5)) for _ in seeds]) if learns else None
                stopped = k == n - 1 and n < max_eps
                store.finish_episode(eid, episode_return=ret, length=length,
                                     feedback_steps=int(length * rng.uniform(0.05, 0.9)), terminated=True,
                                     participant_stopped=stopped, timing={}, evaluation=evaluation)
            ratings = {s: int(rng.integers(0, top // tlx_step(tlx.scale) + 1)) * tlx_step(tlx.scale)
                       for s in SUBSCALE_IDS}
            choices = {key: key.split("|")[int(rng.integers(0, 2))] for key in PAIR_KEYS} if tlx.pairwise else None
            store.save_questionnaire(pid, tname, attempt, cid, "nasa_tlx", tlx.scale,
                                     {"ratings": ratings, "weights_choices": choices})
            store.finish_condition(pid, tname, attempt, cid, "max_episodes" if n == max_eps else "participant")
        store.finish_attempt(pid, tname, attempt)
        store.end_session(session, "completed")
    store.close()


def tlx_step(scale: str) -> int:
    return {"raw10": 1, "tlx100": 5}[scale]


def size_of(data_dir: Path) -> dict[str, float]:
    from study.store import StoreReader

    with StoreReader(data_dir) as reader:
        counts: dict[str, float] = dict(reader.counts())
    return counts | {"db_mb": round((data_dir / "study.db").stat().st_size / 2**20, 1)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--protocol", type=Path, default=ROOT / "protocols" / "tips-corl2020.yaml")
    parser.add_argument("--data-dir", type=Path, help="an existing study (default: the protocol's data_dir)")
    parser.add_argument("--simulate", action="store_true", help="run `study simulate` first (resumes if partial)")
    parser.add_argument("--synthetic", action="store_true", help="a synthetic full-size store in a temp dir")
    parser.add_argument("--synthetic-steps", action="store_true", help="write steps too (slow, not read)")
    parser.add_argument("--workers", type=int, default=2, help="for --simulate")
    parser.add_argument("--repeat", type=int, default=1, help="in-process runs (the fastest is reported)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "analysis_speed.json")
    args = parser.parse_args()

    from analysis.report import build_report
    from study.protocol import load_protocol

    protocol = load_protocol(args.protocol)
    scratch = Path(tempfile.mkdtemp(prefix="analysis-bench-"))
    if args.synthetic:
        data_dir, kind = scratch / "data", "synthetic (study.store, drawn numbers)"
        start = time.perf_counter()
        synthetic_store(args.protocol, data_dir, args.synthetic_steps)
        print(f"synthetic store of {protocol.name} written in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    else:
        data_dir = args.data_dir or (Path.cwd() / protocol.data_dir)
        kind = "simulated (study simulate)"
        if args.simulate:
            print(f"simulating {args.protocol} into {data_dir} ...", file=sys.stderr)
            study_cli("simulate", "--protocol", str(args.protocol), "--data-dir", str(data_dir),
                      "--workers", str(args.workers))
        if not (data_dir / "study.db").exists():
            sys.exit(f"no study in {data_dir}: pass --data-dir of a simulated study, --simulate (tens of minutes for "
                     "tips-corl2020.yaml; --protocol protocols/demo.yaml for a quick run) or --synthetic")
    size = size_of(data_dir)
    runs = []
    for i in range(args.repeat):
        report = build_report(data_dir, protocol, scratch / f"report{i}", skip_baselines=True)
        runs.append({p: report.timings.get(p, 0.0) for p in PHASES})
    phases = min(runs, key=lambda r: sum(r.values()))
    in_process = sum(phases.values())
    cli = study_cli("analyze", "--protocol", str(args.protocol), "--data-dir", str(data_dir), "--out",
                    str(scratch / "report-cli"), "--skip-baselines")

    print(f"\n`study analyze --skip-baselines` on {protocol.name} ({kind}): {size['participants']} participants, "
          f"{size['episodes']} episodes, {size['evaluations']} evaluations, {size['steps']} steps, "
          f"{size['db_mb']} MB\n")
    rows = [[p, f"{phases[p]:.2f}"] for p in PHASES]
    rows += [["total (in process)", f"{in_process:.2f}"],
             ["`study analyze --skip-baselines` (wall, imports included)", f"{cli:.2f}"]]
    print(common.table(["phase", "seconds"], rows))
    print()
    code = common.exit_code([common.Bar(f"`study analyze --skip-baselines` {cli:.1f} s < {GOAL_S:.0f} s",
                                        cli < GOAL_S)])
    common.write_json(args.out, {"protocol": protocol.name, "protocol_file": str(args.protocol), "data": kind,
                                 "data_dir": str(data_dir), "size": size, "phases_s": phases,
                                 "in_process_s": in_process, "cli_wall_s": cli, "goal_s": GOAL_S,
                                 "goal_met": cli < GOAL_S, "repeat": args.repeat})
    return code


if __name__ == "__main__":
    sys.exit(main())
