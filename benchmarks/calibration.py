"""Simulated participants against people: the calibration's acceptance tables.

Imports the 2020 participants (``--legacy``, default ../shared/legacy-2020) into a temporary store,
simulates ``--protocol`` (default protocols/tips-corl2020.yaml) with its simulated participants set to
``--profile`` (default protocols/calibrated-2020.yaml; the protocol so made is written beside the data
directory) into ``--data-dir`` (simulated there if it holds no data; a study there that was not
simulated with this protocol and profile - an imported store, another profile's run - is refused
unless ``--as-it-is``;
``--participants`` restricts the sets, and the tables then say the run was reduced), and prints:

1. every fit target: people mean ± sd (n) beside simulated mean ± sd (n), whole runs; the bar: the
   simulated mean within one people's sd of theirs and the simulated sd within a factor of 2 of
   theirs (both with the target's sd floor, `analysis.calibration.targets.SD_FLOOR`); beside each target
   the chance that an exactly right model passes it with this many people and simulated sets, and per kind
   of target that model's expected number of passes (`analysis.calibration.ceiling`; not a bar);
2. the held-out predictions as they come, beside the people's (never fitted): final TIPS / D-COACH
   evaluations with the t interval of the mean, TIPS better than D-COACH, learning curves (a set
   that stopped earlier keeps its last evaluation: "n carried"), BC;
3. the fit's time, budget and seed (from the profile's ``.fit.json`` beside it, or ``--fit-json``); the
   bar: under an hour. A profile with no fit record (``--profile oracle``: the earlier teachers,
   `benchmarks.common.ORACLE_SIMULATED`) has no such bar.

    python -m benchmarks.calibration [--data-dir DIR] [--participants 1-8] [--workers 2] [--learner people]
                                     [--legacy FOLDER --people 6-8]

``--people`` compares with only those imported participants (default: all of ``--legacy``): with a folder
that also holds participants the profile was not fitted on, ``--people`` naming just them is the held-out
check of the calibration (the targets' bars and the predictions alike are then out of sample).

``--learner people`` simulates the learner the people taught (the 2020 code's settings as far as they are
task settings, `study.importers.tips2020.OLD_CODE_TASKS`) instead of the protocol's (the platform's
defaults): like with like for every comparison.

Writes benchmarks/calibration.json. Exits 1 when a bar fails.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import common

ROOT = Path(__file__).resolve().parents[1]
HOUR = 3600.0


def _chosen(study: dict[str, Any]) -> str:
    """The chosen trial of a fit record's study and its own loss; '-' in records made before the selection."""
    if study.get("selected") is None:
        return "-"
    return f"{study['selected']} ({study['trial_loss']:.3f})"


def people_label(ids: list[int]) -> str:
    """The people compared, as the 2020 folders name them: P1-P5, or P6, P8."""
    if ids == list(range(ids[0], ids[-1] + 1)) and len(ids) > 1:
        return f"P{ids[0]}-P{ids[-1]}"
    return ", ".join(f"P{i}" for i in ids)


def not_default_size(settings: dict[str, Any]) -> str:
    """The settings of a fit's record that make its size differ from `study calibrate`'s defaults, as
    ``name=value`` text ('' when it is the default size)."""
    import dataclasses

    from analysis.calibration.fit import Settings

    default = Settings()
    sizes = [f.name for f in dataclasses.fields(Settings) if f.name not in ("seed", "workers")]
    return ", ".join(f"{k}={settings[k]}" for k in sizes if k in settings and settings[k] != getattr(default, k))


def measure_order(measure: str) -> tuple[int, str, int]:
    """Finals first, then TIPS vs D-COACH, the curves by episode, BC."""
    if measure.endswith(" final"):
        return (0, measure, 0)
    if measure.startswith("TIPS better"):
        return (1, measure, 0)
    if " curve @" in measure:
        method, k = measure.split(" curve @")
        return (2, method, int(k))
    return (3, measure, 0)


def ceiling_summary(fits: Any, exact: Any) -> list[dict[str, Any]]:
    """Per kind of target and over all: targets, passes of the checked profile, an exact model's expected
    passes (both sources), the 90 % range of its count and its chance of passing every one."""
    from analysis.calibration import ceiling

    merged = fits.merge(exact[["task", "target", *ceiling.SOURCES]], on=["task", "target"], how="left")
    merged["kind"] = merged["target"].str.split("/").str[0]  # also for targets the exact model lacks
    out = []
    for kind, g in [*merged.groupby("kind", sort=True), ("all", merged)]:
        probs = g["resampled"].fillna(0.0).to_numpy()
        low, high = ceiling.count_range(probs)
        out.append({"kind": kind, "targets": len(g), "passed": int(g["passes"].sum()),
                    "resampled": float(probs.sum()), "normal": float(g["normal"].fillna(0.0).sum()),
                    "low": low, "high": high, "p_all": float(np.prod(probs))})
    return out


def stored_protocols(data_dir: Path) -> set[str] | None:
    """The hashes of the protocols (profile included) the study in ``data_dir`` was run with; None when it
    holds no data (no store, or no episode yet)."""
    from study.store import StoreReader

    if not (data_dir / "study.db").exists():
        return None
    with StoreReader(data_dir) as store:
        if store.frame("SELECT 1 FROM episodes LIMIT 1").empty:
            return None
        return set(store.frame("SELECT hash FROM protocol_versions")["hash"])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--protocol", type=Path, default=ROOT / "protocols" / "tips-corl2020.yaml")
    parser.add_argument("--data-dir", type=Path, default=ROOT / "data" / "calibration-check")
    parser.add_argument("--legacy", type=Path, default=common.legacy_2020())
    parser.add_argument("--fit-json", type=Path, default=None,
                        help="the fit's record (default: the profile's NAME.fit.json beside it)")
    parser.add_argument("--profile", default=str(ROOT / "protocols" / "calibrated-2020.yaml"),
                        help="the simulated-participant profile to check: a profile file, 'oracle' (the earlier "
                             "teachers, benchmarks.common.ORACLE_SIMULATED) or 'keep' (the protocol's own)")
    parser.add_argument("--participants", default="all", help="the simulated sets: 'all' or ids like 1-8,12")
    parser.add_argument("--people", default="all",
                        help="the imported participants to compare with: 'all' or ids like 6-8 (held out)")
    parser.add_argument("--learner", choices=("protocol", "people"), default="protocol",
                        help="the learner the simulated participants teach: the protocol's, or the one the "
                             "people taught (the 2020 code's settings)")
    parser.add_argument("--as-it-is", action="store_true",
                        help="compare the study in --data-dir whatever made it (another protocol or profile, "
                             "an imported store), instead of refusing it")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "calibration.json")
    args = parser.parse_args(argv)

    from analysis.calibration import ceiling
    from analysis.calibration.compare import cell, fit_targets, held_out, set_values
    from analysis.calibration.run import fit_record_path
    from analysis.load import load_study
    from study.importers.tips2020 import OLD_CODE_TASKS, import_tips2020
    from study.protocol import load_protocol, parse_id_ranges
    from study.simulation import simulate

    profile: Path | str | None = {"keep": None, "oracle": "oracle"}.get(args.profile, Path(args.profile))
    if profile is None:  # the protocol's own: a profile file's record lies beside it
        own = load_protocol(args.protocol).simulated.profile
        profile_file = None if own == "oracle" else args.protocol.parent / own
        checked = f"the protocol's own profile, {own}"
    else:
        profile_file = profile if isinstance(profile, Path) else None
        checked = profile.name if isinstance(profile, Path) else "oracle (the earlier teachers)"
    if args.fit_json is None and profile_file is not None:
        args.fit_json = fit_record_path(profile_file)
    learner = OLD_CODE_TASKS if args.learner == "people" else None
    if profile or learner:
        made = args.data_dir.with_name(args.data_dir.name + "-protocol")
        args.protocol = common.with_profile(args.protocol, profile, made, learner)
    protocol = load_protocol(args.protocol)
    ids = protocol.participant_ids() if args.participants == "all" else parse_id_ranges(args.participants)
    persons = None if args.people == "all" else set(parse_id_ranges(args.people))
    reduced = args.participants != "all"
    simulate_seconds = None
    stored = stored_protocols(args.data_dir)
    if stored is None:
        args.data_dir.mkdir(parents=True, exist_ok=True)
        simulate_seconds = simulate(args.protocol, args.data_dir, ids, workers=args.workers)
    elif not args.as_it_is and protocol.hash() not in stored:
        print(f"--data-dir {args.data_dir}: its study was not simulated with {args.protocol.name} and the profile "
              f"checked ({checked}): an imported store, or another profile's or protocol's run; give a new folder "
              "(the study is simulated there), or --as-it-is to compare that study whatever made it",
              file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        import_tips2020(args.legacy, Path(tmp) / "people")
        people = load_study(Path(tmp) / "people", include_steps=True)  # steps: teleoperation's agreement
        simulated = load_study(args.data_dir, include_steps=True)
        done = simulated.attempts.loc[simulated.attempts["status"] == "completed"]
        chosen = {int(p) for p in done["participant"] if int(p) in set(ids)}
        fits = fit_targets(people, simulated, chosen, persons)
        people_values = set_values(people, persons)
        held = held_out(people, simulated, chosen, persons)
        compared = sorted({int(p) for p in people_values["participant"]})
        reduced = reduced or len(chosen) < len(protocol.participant_ids())
    if not compared:
        print(f"{args.legacy}: none of the participants {args.people} has a set there", file=sys.stderr)
        return 2

    scope = (f"{len(chosen)} of {len(protocol.sets())} sets of {args.protocol.name} (REDUCED RUN: completed "
             "sets only)" if reduced else args.protocol.name)
    if args.as_it_is:
        scope += f"; the study in {args.data_dir} as it is, whatever made it"
    taught = "the people's learner (2020 code)" if args.learner == "people" else "the protocol's learner"
    print(f"## Fit targets: people ({people_label(compared)}) vs simulated ({scope}, profile: {checked}, {taught})\n")
    exact = ceiling.for_comparison(fits, people_values)
    p_exact = {(r.task, r.target): r.resampled for r in exact.itertuples()}
    rows = [(r.task, r.target, cell(r.mean_people, r.sd_people, int(r.n_people)),
             cell(r.mean_sim, r.sd_sim, int(r.n_sim) if r.n_sim == r.n_sim else 0),
             f"{r.z_mean:+.2f}", f"{r.z_sd:+.2f}", "pass" if r.passes else "FAIL",
             f"{p_exact[(r.task, r.target)]:.2f}" if (r.task, r.target) in p_exact else "-")
            for r in fits.itertuples()]
    print(common.table(["task", "target", "people mean ± sd (n)", "simulated mean ± sd (n)", "z mean", "log2 sd ratio",
                        "bar", "an exact model passes (p)"], rows))
    summary = ceiling_summary(fits, exact)
    print("\n## What the bar can show with this many people\n")
    print("An exactly right model - its sets drawn from the people's own distribution, here their values resampled\n"
          "(or a normal with their mean and sd) - still fails targets: both sides are small samples. Expected passes\n"
          "(sum of per-target probabilities, 4000 draws each) and the 90 % range of the count (targets independent):\n")
    print(common.table(["kind of target", "targets", "this profile passes",
                        "exact model, resampled: expected [90 % range]", "exact model, normal: expected",
                        "P(exact model passes all)"],
                       [(s["kind"], s["targets"], s["passed"], f"{s['resampled']:.1f} [{s['low']}, {s['high']}]",
                         f"{s['normal']:.1f}", f"{s['p_all']:.1e}") for s in summary]))
    print("\n## Held-out predictions (never fitted), as they come\n")
    print("Final: normalised policy evaluation after the last episode, mean ± sd (n) [t interval of the mean, 95 %].")
    wide = held.pivot_table(index=["task", "measure"], columns="who", values=["mean", "sd", "n", "low", "high",
                                                                                "carried"], aggfunc="first",
                              dropna=False)  # keep a column that is all NaN (one person: no sd)
    hrows = []
    wide = wide.loc[sorted(wide.index, key=lambda k: (k[0], measure_order(k[1])))]
    for (task, measure), r in wide.iterrows():
        def show(who: str, r=r, measure=measure) -> str:
            if ("n", who) not in r or r[("n", who)] != r[("n", who)]:
                return "not available"
            n = int(r[("n", who)])
            if measure.startswith("TIPS better"):
                return f"{int(r[('mean', who)])} of {n} sets"
            text = cell(r[("mean", who)], r[("sd", who)], n)
            if r[("low", who)] == r[("low", who)]:
                text += f" [{r[('low', who)]:.2f}, {r[('high', who)]:.2f}]"
            carried = int(r[("carried", who)]) if r[("carried", who)] == r[("carried", who)] else 0
            return text + (f" ({carried} carried)" if carried else "")
        hrows.append((task, measure, show("people"), show("simulated")))
    print(common.table(["task", "measure", "people", "simulated"], hrows))
    print("\nBC (simulated): not computed here (BC* needs `study analyze` on the simulated store).")

    fit_record = json.loads(args.fit_json.read_text()) if args.fit_json and args.fit_json.exists() else None
    print("\n## The fit\n")
    if fit_record:
        s = fit_record["settings"]
        print(common.table(["fit seconds", "budget (trials per study)", "studies", "seed", "workers",
                            "people per trial", "horizon"],
                           [(f"{fit_record['seconds']:.0f}", s["budget"], len(fit_record["studies"]), s["seed"],
                             s["workers"], f"{s['people']} / {s.get('people_teaching', s['people'])}",
                             "whole runs" if s["horizon"] is None else s["horizon"])]))
        print("\n" + common.table(["study", "loss (selection's people)", "chosen trial (its loss on the fit's)",
                                   "trials", "of them resumed", "seconds (this run)"],
                                  [(x["name"], f"{x['loss']:.3f}", _chosen(x), x["trials"], x.get("resumed", 0),
                                    f"{x['seconds']:.0f}") for x in fit_record["studies"]]))
    elif args.fit_json is None:
        print(f"no fit record: {checked} was not fitted (--fit-json names one)")
    else:
        print(f"no fit record at {args.fit_json}")
    print("\nTimings on a shared 2-core machine.")
    if simulate_seconds is not None:
        print(f"Simulating the protocol took {simulate_seconds:.0f} s with {args.workers} workers.")

    bars = [common.Bar(f"fit target {r.task} {r.target}: mean within 1 sd, sd within x2", bool(r.passes))
            for r in fits.itertuples()]
    if fit_record:
        resumed = sum(x.get("resumed", 0) for x in fit_record["studies"])
        other = not_default_size(fit_record["settings"])
        if other:  # a bigger (or smaller) fit's time says nothing about the default's
            bars.append(common.Bar(f"fit at the default budget within an hour on 2 cores: not measured, this fit's "
                                   f"size was not the default ({other}; {fit_record['seconds']:.0f} s)", False))
        elif resumed:  # the trials run before are not in the time: it cannot pass for a whole fit's
            bars.append(common.Bar(f"fit at the default budget within an hour on 2 cores: not measured, {resumed} "
                                   f"of its trials ran before the recorded {fit_record['seconds']:.0f} s (a resumed "
                                   "fit; fit afresh to time it)", False))
        else:
            bars.append(common.Bar(f"fit at the default budget within an hour on 2 cores "
                                   f"({fit_record['seconds']:.0f} s)", fit_record["seconds"] < HOUR))
    common.write_json(args.out, {
        "protocol": str(args.protocol.name), "profile": checked,
        "fit_record": str(args.fit_json) if fit_record else None,
        "learner": args.learner, "participants": args.participants,
        "people": compared,
        "reduced": reduced,
        "simulate_seconds": simulate_seconds, "fit_targets": json.loads(fits.to_json(orient="records")),
        "held_out": json.loads(held.to_json(orient="records")), "fit": fit_record,
        "exact_model": json.loads(exact.to_json(orient="records")), "exact_model_summary": summary,
        "bars": [{"text": b.text, "met": b.met} for b in bars], "time": time.strftime("%Y-%m-%d %H:%M")})
    return common.exit_code(bars)


if __name__ == "__main__":
    sys.exit(main())
