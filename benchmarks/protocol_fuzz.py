"""Protocol fuzzer: mutated protocols must validate and work, or be refused with a located error, quickly.

Hypothesis mutates the shipped protocols two ways: as data (a value anywhere replaced by a hostile
one - huge, infinite, negative, text, markup, other scripts' digits, nested - a key removed or an
unknown one added) and as text (bytes inserted, lines doubled or cut, YAML syntax such as anchors,
aliases, tags, brackets, tabs and NULs spliced in). Every case is loaded from a file, as
`study validate` does, and must end one of two ways within `LIMIT_S`:

- accepted, and then usable: every group's task is built and reads a zero observation, the first
  participant of each group gets an assignment and a simulated teacher, the TLX model builds, the
  protocol hashes - what `study run` does first;
- refused with a `ProtocolError` whose every line names the file, a line and a column.

Anything else (another exception, a line without a location, a slow case) is a failure.

    python -m benchmarks.protocol_fuzz --cases 1000   # prints a Markdown table, writes protocol_fuzz.json

The suite runs the same check on a few hundred cases (tests/test_protocol_fuzz.py).
"""

from __future__ import annotations

import argparse
import copy
import shutil
import statistics
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from benchmarks.common import table, write_json
from study import design
from study.protocol import ProtocolError, load_protocol
from tips.teachers.tlx import TlxModelParams

ROOT = Path(__file__).resolve().parents[1]
BASES = [ROOT / "protocols" / "demo.yaml", ROOT / "protocols" / "tips-corl2020.yaml"]
PROFILES = [ROOT / "protocols" / "calibrated-2020.yaml"]
LIMIT_S = 5.0

HOSTILE_VALUES = st.one_of(
    st.integers(min_value=-(2**80), max_value=2**80),
    st.sampled_from([0, -1, 1, 2**63, 2**64, 10**18, 10**30]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([float("inf"), float("-inf"), float("nan"), 1e308, -0.0, 1e-320]),
    st.booleans(),
    st.none(),
    st.text(max_size=30),
    st.sampled_from(["\u0663", "\uff11-\uff14", "1-8,12", "0", "-1", "1e30", "[/nope]", "[bold]x", "\u00e0",
                     "8e4", "1_000", "all", "tips", "state", "lander_velocity", "lander_position", "fixed"]),
    st.lists(st.integers(min_value=-5, max_value=2**64), max_size=5),
    st.lists(st.floats(allow_nan=True), max_size=4),
    st.dictionaries(st.text(max_size=8), st.integers(), max_size=3),
)
SNIPPETS = ["&a ", "*a", "*b", "<<: *a\n", "[", "]", "{", "}", ": ", "\n- ", "\t", "\x00", "!!binary ",
            "!!python/object ", "? ", "|\n", ">\n", "'", '"', "#", "\n  ", "---\n", "...\n", "%YAML 1.1\n", "1e400",
            "2001-13-45", "\ufeff", "&a [*a]", "\xa0", "\u2028"]


def _paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path to a value of the document (mapping keys and list indices)."""
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for k, v in data.items():
            out.extend(_paths(v, (*prefix, k)))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out.extend(_paths(v, (*prefix, i)))
    return out


@st.composite
def data_mutation(draw: st.DrawFn) -> bytes:
    base = yaml.safe_load(draw(st.sampled_from(BASES)).read_text())
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)
        path = draw(st.sampled_from(paths))
        parent = doc
        for part in path[:-1]:
            parent = parent[part]
        action = draw(st.sampled_from(["replace", "replace", "replace", "delete", "add"]))
        if action == "replace":
            parent[path[-1]] = draw(HOSTILE_VALUES)
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(["nope", "max_episode", "features", "seed", "tlx", "overrides",
                                         "error_constant", "n_explore", "dead_band"]))] = draw(HOSTILE_VALUES)
        if not isinstance(doc, dict):
            break
    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True).encode("utf-8")


@st.composite
def text_mutation(draw: st.DrawFn) -> bytes:
    raw = draw(st.sampled_from(BASES)).read_bytes()
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, len(raw)))
        kind = draw(st.sampled_from(["snippet", "snippet", "bytes", "cut", "double"]))
        if kind == "snippet":
            raw = raw[:at] + draw(st.sampled_from(SNIPPETS)).encode("utf-8") + raw[at:]
        elif kind == "bytes":
            raw = raw[:at] + draw(st.binary(min_size=1, max_size=8)) + raw[at:]
        elif kind == "cut":
            raw = raw[:at] + raw[at + draw(st.integers(1, 200)):]
        else:
            lines = raw.split(b"\n")
            i = draw(st.integers(0, len(lines) - 1))
            raw = b"\n".join(lines[:i] + [lines[i]] * draw(st.integers(2, 3)) + lines[i + 1:])
    return raw


MUTATIONS = st.one_of(data_mutation(), text_mutation())


def use(protocol: Any) -> None:
    """What `study run` does with a protocol before the first step: it must not fail on an accepted one."""
    protocol.hash()
    TlxModelParams.from_dict(protocol.simulated.tlx)
    for task in protocol.simulated.per_task:
        TlxModelParams.from_dict(protocol.simulated.tlx_values(task))
    for group in range(len(protocol.tasks)):
        pid = protocol.group_ids(group)[0]
        task = protocol.make_task(pid)
        features = task.phi(np.zeros(task.obs_dim))
        assert features.shape == (task.n_features,), (task.name, features.shape)
        assignment = design.assign(protocol, pid)
        protocol.teacher_params(pid, assignment.seed)
        protocol.space_teachers(pid, assignment.seed, task.name)
        for cid in assignment.conditions:
            protocol.condition(cid)


@dataclass
class Tally:
    """Outcomes of the cases run so far."""

    counts: Counter = field(default_factory=Counter)
    seconds: list[float] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)

    def check(self, content: bytes, directory: Path) -> str:
        """Load one case from a file; its outcome ('accepted', 'refused' or a failure kind)."""
        path = directory / "case.yaml"
        path.write_bytes(content)
        for profile in PROFILES:  # a case names its profile file relative to itself, as the bases do
            if not (directory / profile.name).exists():
                shutil.copy(profile, directory / profile.name)
        started = time.perf_counter()
        try:
            protocol = load_protocol(path)
            use(protocol)
            outcome = "accepted"
        except ProtocolError as exc:
            located = all(i.source == str(path) and i.line is not None and i.column is not None for i in exc.issues)
            outcome = "refused" if located else "refused without a location"
            if not located:
                self.failures.append(f"{outcome}: {exc}"[:300])
        except Exception as exc:  # what the fuzzer is for
            outcome = "traceback"
            self.failures.append(f"{type(exc).__name__}: {exc}"[:300] + f"\n{content[:400]!r}")
        elapsed = time.perf_counter() - started
        self.seconds.append(elapsed)
        if elapsed > LIMIT_S:
            self.failures.append(f"slow ({elapsed:.1f} s): {content[:200]!r}")
            outcome = f"slower than {LIMIT_S:g} s"
        self.counts[outcome] += 1
        return outcome


def run(cases: int, seed: int) -> Tally:
    tally = Tally()
    with tempfile.TemporaryDirectory() as tmp:
        @settings(max_examples=cases, deadline=None, database=None, derandomize=False,
                  suppress_health_check=list(HealthCheck), phases=("generate",))
        @given(MUTATIONS)
        def fuzz(content: bytes) -> None:
            tally.check(content, Path(tmp))

        from hypothesis import seed as hypothesis_seed

        hypothesis_seed(seed)(fuzz)()
    return tally


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    started = time.perf_counter()
    tally = run(args.cases, args.seed)
    total = sum(tally.counts.values())
    bad = total - tally.counts["accepted"] - tally.counts["refused"]
    rows = [[k, v] for k, v in sorted(tally.counts.items())]
    rows += [["cases", total], ["median s per case", f"{statistics.median(tally.seconds):.3f}"],
             ["slowest case, s", f"{max(tally.seconds):.3f}"], ["wall time, s", f"{time.perf_counter() - started:.0f}"]]
    print(table(["outcome", "count"], rows))
    bars = {f"at least {args.cases} cases": total >= args.cases,
            "no traceback, no unlocated refusal, none slow": bad == 0}
    for name, ok in bars.items():
        print(f"{'PASS' if ok else 'FAIL'}: {name}")
    for failure in tally.failures[:20]:
        print(f"  {failure}")
    write_json(Path(__file__).with_suffix(".json"), {
        "cases": total, "seed": args.seed, "counts": dict(tally.counts),
        "median_s": statistics.median(tally.seconds), "max_s": max(tally.seconds), "failures": tally.failures[:50],
        "bars": bars})
    return 0 if all(bars.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
