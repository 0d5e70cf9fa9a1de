"""Counterbalancing and seeds: Latin-square properties, assignments, seed streams, plan warnings."""

from __future__ import annotations

import itertools
import math
from collections import Counter

import pytest

from study import design
from study.protocol import Protocol, parse_protocol

NS = range(2, 9)


def protocol(sizes: tuple[int, ...] = (8,), scheme: str = "williams", n_conditions: int = 4,
             seed: int = 3) -> Protocol:
    methods = ["teleop_action", "teleop_state", "dcoach", "tips"]
    spaces = {"teleop_action": "action", "teleop_state": "state", "dcoach": "action", "tips": "state"}
    conditions = "".join(
        f"  - {{id: c{i}, method: {methods[i % 4]}, space: {spaces[methods[i % 4]]}, label: C{i}}}\n"
        for i in range(n_conditions))
    tasks = "".join(f"  - {{task: {['cartpole', 'reacher', 'lunarlander'][i % 3]}, participants: {k}}}\n"
                    for i, k in enumerate(sizes))
    return parse_protocol(f"name: d\nseed: {seed}\ncounterbalancing: {scheme}\n"
                          f"conditions:\n{conditions}tasks:\n{tasks}")


def is_permutation(seq: list[int], n: int) -> bool:
    return sorted(seq) == list(range(n))


# --------------------------------------------------------------------------- orders


@pytest.mark.parametrize("n", NS)
def test_williams_square_is_balanced(n):
    square = design.williams_square(n)
    assert len(square) == (n if n % 2 == 0 else 2 * n)
    assert all(is_permutation(row, n) for row in square)
    reps = len(square) // n
    for position in range(n):
        assert Counter(row[position] for row in square) == {c: reps for c in range(n)}
    pairs = Counter(p for row in square for p in itertools.pairwise(row))
    assert set(pairs) == {(a, b) for a in range(n) for b in range(n) if a != b}
    assert len(set(pairs.values())) == 1


def test_williams_small_cases():
    assert design.williams_square(1) == [[0]]
    assert design.williams_square(4)[0] == [0, 1, 3, 2]
    with pytest.raises(ValueError):
        design.williams_square(0)


@pytest.mark.parametrize("n", NS)
def test_full_fixed_random(n):
    full = design.condition_sequences("full", n, 0, 0)
    assert len(full) == math.factorial(n) and len({tuple(s) for s in full}) == len(full)
    assert full == sorted(full) and all(is_permutation(s, n) for s in full)
    assert design.condition_sequences("fixed", n, 5, 0) == [list(range(n))]
    rand = design.condition_sequences("random", n, 12, seed=4)
    assert len(rand) == 12 and all(is_permutation(s, n) for s in rand)
    assert rand == design.condition_sequences("random", n, 12, seed=4)
    assert design.condition_sequences("random", n, 5, seed=4) == rand[:5]  # more participants: same start
    assert rand != design.condition_sequences("random", n, 12, seed=5)
    assert design.condition_sequences("williams", n, 0, 0) == design.williams_square(n)


def test_unknown_scheme():
    with pytest.raises(ValueError, match="schemes: williams, full, fixed, random"):
        design.condition_sequences("latin", 4, 4, 0)


# --------------------------------------------------------------------------- assignments


def test_assignment_is_deterministic_and_cycles_through_the_square():
    p = protocol((8, 6))
    table = design.assignments(p)
    assert table == design.assignments(protocol((8, 6)))
    assert design.assign(p, 3) == table[2]
    assert [a.sequence_index for a in table] == [0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1]
    assert [a.task for a in table] == ["cartpole"] * 8 + ["reacher"] * 6
    square = design.williams_square(4)
    a = design.assign(p, 10)  # second participant of the reacher group
    assert a.conditions == tuple(f"c{i}" for i in square[1]) and a.seed == design.participant_seed(3, 10)
    rows = design.plan_table(p)
    assert rows[0] == {"participant": 1, "task": "cartpole", "sequence": 1,
                       "order": " -> ".join(table[0].conditions), "seed": table[0].seed}
    # the random scheme is reproducible from the study seed
    r = [a.conditions for a in design.assignments(protocol((8,), "random"))]
    assert r == [a.conditions for a in design.assignments(protocol((8,), "random"))]
    assert r != [a.conditions for a in design.assignments(protocol((8,), "random", seed=4))]


def test_balance_counts_positions_and_neighbours():
    b = design.balance(protocol((8,)), "cartpole")
    assert b["participants"] == 8
    assert all(count == 2 for position in b["positions"] for count in position.values())
    assert all(count == 2 for row in b["pairs"].values() for count in row.values())
    b = design.balance(protocol((6,)), "cartpole")
    assert [sum(pos.values()) for pos in b["positions"]] == [6] * 4


# --------------------------------------------------------------------------- seeds


def test_seeds_are_stable_and_distinct():
    assert design.participant_seed(2020, 1) == 3012128320  # changing the derivation breaks resumption
    seeds = [design.participant_seed(1, p) for p in range(1, 1001)]
    assert len(set(seeds)) == len(seeds) and all(0 <= s < 2**32 for s in seeds)
    assert design.participant_seed(1, 5) != design.participant_seed(2, 5)
    ps = seeds[0]
    episodes = [design.episode_seed(ps, k) for k in range(50)]
    assert len(set(episodes)) == 50 and episodes == [design.episode_seed(ps, k) for k in range(50)]
    practice = [design.practice_seed(ps, k) for k in range(5)]
    evaluation = design.evaluation_seeds(ps, 10)
    assert evaluation == design.evaluation_seeds(ps, 10) and design.evaluation_seeds(ps, 3) == evaluation[:3]
    assert len(set(episodes) | set(practice) | set(evaluation)) == 65
    assert design.episode_seed(ps, 0) != design.episode_seed(seeds[1], 0)
    agents = {design.agent_seed(ps, c) for c in ("tips", "dcoach", "teleop_state", "teleop_action")}
    assert len(agents) == 4 and design.agent_seed(ps, "tips") == design.agent_seed(ps, "tips")


def test_episode_seeds_are_the_same_in_every_condition():
    p = protocol((4,))
    a = design.assign(p, 2)
    # the episode seed depends on the participant and the episode only, never on the condition
    per_condition = {c: [design.episode_seed(a.seed, k) for k in range(3)] for c in a.conditions}
    assert len({tuple(v) for v in per_condition.values()}) == 1


# --------------------------------------------------------------------------- warnings


def test_plan_warnings_name_the_over_represented_sequences():
    p = protocol((8, 8, 6))
    warnings = design.plan_warnings(p)
    assert len(warnings) == 1
    square = design.williams_square(4)
    orders = [" -> ".join(f"c{i}" for i in square[s]) for s in (0, 1)]
    assert warnings[0].startswith("lunarlander: 6 participants do not fill whole squares of 4 sequences; "
                                  "sequences 1, 2 are used twice, 3, 4 once")
    assert all(o in warnings[0] for o in orders)
    assert design.plan_warnings(protocol((8, 4))) == []
    assert "24" in design.plan_warnings(protocol((8,), "full"))[0]
    assert "confounded" in design.plan_warnings(protocol((8,), "fixed"))[0]
    assert design.plan_warnings(protocol((5,), "random")) == []
    assert design.plan_warnings(protocol((6,), n_conditions=3)) == []  # odd: 2n = 6 sequences
