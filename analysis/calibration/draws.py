"""The fit's simulated people: a profile's variation drawn stratified over a group of people.

A study draws each varied field of a simulated participant uniformly from its range, independently
per participant (`study.teacher_profile.draw_teacher`). The fit judges a profile by a few simulated
people (6-8 per trial), and independent draws make their mean and spread partly luck: a trial's people
may all be slow or all be quick, and the fit then tunes the profile to that luck. Here each field's
range is cut into as many equal strata as the group has people and each person gets one stratum, at a
random point within it (a Latin hypercube): every person's value is still uniform over the range, as in
a study, but the group covers the whole range. The strata are assigned by a permutation per field,
drawn from (seed, the group, the field's name) alone, so, as in a study, a person reads each space's
range of a field at the same quantile (slow in one space, slow in the other), and the group is the
same in every trial.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from study.teacher_profile import TEACHER_VARIATION_FIELDS
from tips.seeding import stable_hash
from tips.teachers import TeacherParams


def quantiles(seed: int, people: range, name: str) -> dict[int, float]:
    """Per person of ``people`` the quantile in [0, 1) at which they read field ``name``'s range: one per
    stratum of width 1 / len(people), assigned by a permutation."""
    n = len(people)
    rng = np.random.default_rng(np.random.SeedSequence(
        [seed, people.start, n, stable_hash("stratified-variation"), stable_hash(name)]))
    strata, within = rng.permutation(n), rng.random(n)
    return {person: float((strata[i] + within[i]) / n) for i, person in enumerate(people)}


def stratified_teachers(teacher: dict[str, Any], variation: dict[str, Any], seed: int,
                        people: range) -> dict[int, TeacherParams]:
    """``teacher`` for each person of ``people``, each ``variation`` field ({name: [low, high]}) read at the
    person's stratified quantile (`quantiles`): integers uniform over low..high, reals over [low, high]."""
    values: dict[int, dict[str, Any]] = {person: dict(teacher) for person in people}
    for name, (low, high) in sorted(variation.items()):
        for person, q in quantiles(seed, people, name).items():
            if TEACHER_VARIATION_FIELDS[name] == "int":
                values[person][name] = min(int(math.floor(low + q * (high - low + 1))), int(high))
            else:
                values[person][name] = float(low + q * (high - low))
    return {person: TeacherParams.from_dict(v) for person, v in values.items()}
