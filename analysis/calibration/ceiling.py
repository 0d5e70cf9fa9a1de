"""What the calibration's bar can show at the people's sample sizes: how often an exactly right model passes.

The acceptance compares, per target, the people's mean and between-person sd (n = 2-5 sets per task in
the 2020 data) with a simulated study's (n = 6-8 sets): mean within one people's sd, sd within a factor
of 2 (`targets.compare`). Both sides are samples, so a model that draws its sets from the very
distribution the people came from still fails some targets, and more often the fewer people there are.
`pass_probability` measures that by simulation, with two stand-ins for the people's distribution:

- ``resampled``: the people's own values, drawn with replacement (keeps ties, caps and the 0-10 grid
  of the ratings; with two people the "distribution" is just their two values);
- ``normal``: a normal with the people's mean and sd (the target's sd floor where they agree exactly).

Neither is fitted to anything; the simulated model plays no part. The expected number of targets an exact
model passes is the sum of the probabilities (each target drawn on its own).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from analysis.calibration import targets

SOURCES = ("resampled", "normal")


def _sd(x: np.ndarray) -> np.ndarray:
    return x.std(axis=1, ddof=1) if x.shape[1] > 1 else np.full(x.shape[0], np.nan)


def pass_probability(target: str, values: np.ndarray, n_sim: int, draws: int, rng: np.random.Generator,
                     source: str = "resampled") -> float:
    """Share of ``draws`` studies in which an exactly right model passes ``target``'s bar: the people's
    ``len(values)`` sets and ``n_sim`` simulated sets both drawn from ``source`` (see the module)."""
    values = np.asarray(values, dtype=float)
    if source not in SOURCES:
        raise ValueError(f"source {source!r}: one of {', '.join(SOURCES)}")
    if len(values) == 0 or n_sim < 1 or draws < 1:
        raise ValueError("need at least one people's value, one simulated set and one draw")
    n = len(values)
    draw: Callable[[int], np.ndarray]
    if source == "resampled":
        def draw(k: int) -> np.ndarray:
            return rng.choice(values, size=(draws, k), replace=True)
    else:
        sd = float(values.std(ddof=1)) if n > 1 else 0.0
        scale = sd if sd > 0 else targets.SD_FLOOR[targets.kind_of(target)]
        mean = float(values.mean())

        def draw(k: int) -> np.ndarray:
            return rng.normal(mean, scale, size=(draws, k))
    people, sim = draw(n), draw(n_sim)
    p_mean, s_mean, p_sd, s_sd = people.mean(axis=1), sim.mean(axis=1), _sd(people), _sd(sim)
    passed = [targets.compare(target, float(a), float(b), float(c), float(d)).passes
              for a, b, c, d in zip(p_mean, p_sd, s_mean, s_sd, strict=True)]
    return float(np.mean(passed))


def ceiling_table(people_values: pd.DataFrame, n_sim: Mapping[tuple[str, str], int], draws: int = 4000,
                  seed: int = 0) -> pd.DataFrame:
    """Per (task, target) of ``people_values`` (`targets.per_set` rows) that ``n_sim`` names (its number of
    simulated sets): the people's n and an exactly right model's pass probability under each source."""
    rows = []
    for (task, target), g in people_values.groupby(["task", "target"], sort=True):
        if (task, target) not in n_sim:
            continue
        rng = np.random.default_rng([seed, len(rows)])
        row = {"task": task, "target": target, "kind": targets.kind_of(target), "n_people": len(g),
               "n_sim": int(n_sim[(task, target)])}
        for source in SOURCES:
            row[source] = pass_probability(target, g["value"].to_numpy(), row["n_sim"], draws, rng, source)
        rows.append(row)
    return pd.DataFrame(rows, columns=["task", "target", "kind", "n_people", "n_sim", *SOURCES])


def count_distribution(probabilities: Sequence[float]) -> np.ndarray:
    """P(k targets pass), k = 0..len, for independent targets passing with ``probabilities``."""
    dist = np.ones(1)
    for p in probabilities:
        dist = np.convolve(dist, [1.0 - p, p])
    return dist


def count_range(probabilities: Sequence[float], level: float = 0.9) -> tuple[int, int]:
    """The central ``level`` range of the number of targets passed (`count_distribution`)."""
    cdf = np.cumsum(count_distribution(probabilities))
    tail = (1.0 - level) / 2.0
    return int(np.searchsorted(cdf, tail)), int(np.searchsorted(cdf, 1.0 - tail))


def for_comparison(fits: pd.DataFrame, people_values: pd.DataFrame, draws: int = 4000, seed: int = 0
                   ) -> pd.DataFrame:
    """`ceiling_table` for the targets of a `targets.comparison_table` (``fits``), with its simulated n."""
    n_sim = {(r.task, r.target): int(r.n_sim) for r in fits.itertuples() if r.n_sim == r.n_sim and r.n_sim >= 1}
    return ceiling_table(people_values, n_sim, draws, seed)
