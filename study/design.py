"""Counterbalancing and seeds: which set (participant, task) does which condition when, on which seeds.

Condition orders (`condition_sequences`) are lists of condition indices into
``protocol.conditions``. Participant k (0-based, by sorted id) of a task group gets sequence
``k % len(sequences)``, so each task group runs through the same orders independently; a person
who does several tasks has one set, with its own order, in each of their groups.

A set's seed (`set_seed`) is the participant's seed (`participant_seed`) for the participant's
first task (in the order of the groups), and a seed of (study seed, participant, task) for any
further task: a participant with one task keeps the seed they always had, and adding a task to a
participant leaves the seeds of their other sets as they were.

Seeds all derive from the study seed by `numpy.random.SeedSequence`, one stream per purpose
(episodes, practice, evaluation, agents), so no two purposes share draws and adding participants,
episodes or conditions never changes the seeds that already exist. Every episode k of a participant
starts from the same environment seed in every condition, as in the paper ("the same random seed is
used for all four experiments").
"""

from __future__ import annotations

import itertools
from collections import Counter
from dataclasses import dataclass
from typing import Any

import numpy as np

from study.protocol import Issue, Protocol, ProtocolError, format_id_ranges
from tips.seeding import stable_hash

SCHEMES = ("williams", "full", "fixed", "random", "recorded")


# --------------------------------------------------------------------------- condition orders


def williams_square(n: int) -> list[list[int]]:
    """Williams' balanced Latin square of conditions 0..n-1.

    Even n: n sequences; odd n: 2n (the square and its mirror image). Every condition appears once
    in every position (per n sequences) and every ordered pair of neighbours equally often. n = 1
    gives the single sequence [0].
    """
    if n < 1:
        raise ValueError(f"n = {n}; expected at least 1 condition")
    if n == 1:
        return [[0]]
    # First row 0, 1, n-1, 2, n-2, ...; every other row adds a constant mod n.
    first, lo, hi = [0], 1, n - 1
    while len(first) < n:
        first.append(lo)
        lo += 1
        if len(first) < n:
            first.append(hi)
            hi -= 1
    square = [[(c + r) % n for c in first] for r in range(n)]
    return square if n % 2 == 0 else square + [row[::-1] for row in square]


def condition_sequences(scheme: str, n: int, count: int, seed: int) -> list[list[int]]:
    """Condition orders of ``scheme`` for ``n`` conditions.

    williams: `williams_square`; full: all n! permutations in lexicographic order; fixed: the
    identity; random: ``count`` permutations drawn from ``seed`` (the first k are the same for any
    count >= k). ``count`` matters only for random.
    """
    if n < 1:
        raise ValueError(f"n = {n}; expected at least 1 condition")
    if scheme == "williams":
        return williams_square(n)
    if scheme == "full":
        return [list(p) for p in itertools.permutations(range(n))]
    if scheme == "fixed":
        return [list(range(n))]
    if scheme == "random":
        rng = np.random.default_rng(np.random.SeedSequence([seed, stable_hash("random-orders")]))
        return [[int(c) for c in rng.permutation(n)] for _ in range(max(count, 1))]
    if scheme == "recorded":  # no plan: the protocol's order stands in until the data say otherwise
        return [list(range(n))]
    raise ValueError(f"unknown counterbalancing scheme {scheme!r}; schemes: {', '.join(SCHEMES)}")


# --------------------------------------------------------------------------- seeds


def _seed(*entropy: int | str) -> int:
    words = [stable_hash(e) if isinstance(e, str) else int(e) for e in entropy]
    return int(np.random.SeedSequence(words).generate_state(1, np.uint32)[0])


def participant_seed(study_seed: int, participant: int) -> int:
    """The participant's 32-bit seed, from the study seed and the participant id."""
    return _seed(study_seed, participant)


def set_seed(protocol: Protocol, participant: int, task: str) -> int:
    """The seed of the set (participant, task); see the module docstring."""
    if protocol.tasks_of(participant)[0] == task:
        return participant_seed(protocol.seed, participant)
    return _seed(protocol.seed, participant, "task", task)


def exploration_seed(participant_seed: int) -> int:
    """Seed of a participant's one exploration phase, shared by the set's conditions that explore."""
    return _seed(participant_seed, "exploration")


def episode_seed(participant_seed: int, episode: int) -> int:
    """Environment seed of episode ``episode`` (0-based): the same in every condition of a participant."""
    return _seed(participant_seed, "episode", episode)


def practice_seed(participant_seed: int, episode: int) -> int:
    """Environment seed of practice episode ``episode`` (0-based); a stream apart from `episode_seed`."""
    return _seed(participant_seed, "practice", episode)


def evaluation_seeds(participant_seed: int, n: int) -> tuple[int, ...]:
    """The ``n`` fixed environment seeds of the policy evaluation after every episode of a participant."""
    return tuple(_seed(participant_seed, "evaluation", i) for i in range(n))


def agent_seed(participant_seed: int, condition_id: str) -> int:
    """Seed of the agent (networks, sampling) of one condition of a participant."""
    return _seed(participant_seed, "agent", condition_id)


# --------------------------------------------------------------------------- assignments


@dataclass(frozen=True)
class Assignment:
    """What one set (participant, task) is: its condition order (ids) and seed."""

    participant: int
    task: str
    sequence_index: int  # 0-based index into the group's condition sequences
    conditions: tuple[str, ...]
    seed: int


def _sequences(protocol: Protocol, group: int) -> list[list[int]]:
    # Random orders are drawn from the study seed alone: participant k of every group gets the same
    # order, as the squares do.
    return condition_sequences(protocol.counterbalancing, len(protocol.conditions),
                               len(protocol.group_ids(group)), protocol.seed)


def assign(protocol: Protocol, participant: int, task: str | None = None) -> Assignment:
    """The condition order and seed of the set (participant, task); ``task`` may be left out for a
    participant with one task. ProtocolError for an unknown id or task."""
    group = protocol.group_index(participant, task)
    index = protocol.group_ids(group).index(participant)
    sequences = _sequences(protocol, group)
    k = index % len(sequences)
    task = protocol.tasks[group].task
    return Assignment(
        participant=participant,
        task=task,
        sequence_index=k,
        conditions=tuple(protocol.conditions[c].id for c in sequences[k]),
        seed=set_seed(protocol, participant, task),
    )


def assignments(protocol: Protocol) -> list[Assignment]:
    """Every set's assignment, by participant id, then in the order of the groups."""
    return [assign(protocol, p, t) for p, t in protocol.sets()]


def _order(protocol: Protocol, sequence: list[int]) -> str:
    return " -> ".join(protocol.conditions[c].id for c in sequence)


def _times(n: int) -> str:
    return {0: "not at all", 1: "once", 2: "twice"}.get(n, f"{n} times")


def plan_warnings(protocol: Protocol) -> list[str]:
    """Problems of the design worth a researcher's attention, one sentence each.

    Williams and full: a group whose size is not a multiple of the number of sequences (positions
    and neighbours are then not balanced); the over-represented sequences are named with their
    orders. Fixed: the order is confounded with position.
    """
    warnings = []
    n = len(protocol.conditions)
    if protocol.counterbalancing == "recorded":
        warnings.append("counterbalancing 'recorded': the orders were not planned here; each set's order is "
                        "the one recorded in its data (e.g. imported runs)")
    if protocol.counterbalancing == "fixed" and n > 1:
        order = _order(protocol, list(range(n)))
        warnings.append(f"counterbalancing 'fixed': every participant does {order}, "
                        "so condition and position (practice, fatigue) are confounded")
    if protocol.counterbalancing not in ("williams", "full"):
        return warnings
    unit = "squares" if protocol.counterbalancing == "williams" else "sets"
    for g, group in enumerate(protocol.tasks):
        sequences = _sequences(protocol, g)
        size, m = len(protocol.group_ids(g)), len(sequences)
        if size % m == 0:
            continue
        uses = Counter(i % m for i in range(size))
        by_count: dict[int, list[int]] = {}
        for s in range(m):
            by_count.setdefault(uses[s], []).append(s + 1)
        counts = sorted(by_count.items(), reverse=True)
        seqs = by_count[counts[0][0]]
        parts = [f"{'sequence' if len(seqs) == 1 else 'sequences'} {_numbers(seqs)} "
                 f"{'is' if len(seqs) == 1 else 'are'} used {_times(counts[0][0])}"]
        parts += [f"{_numbers(seqs)} {_times(c)}" for c, seqs in counts[1:]]
        if len(seqs) <= 6:
            over = "; ".join(f"{s}: {_order(protocol, sequences[s - 1])}" for s in seqs)
        else:
            over = f"sequences {_numbers(seqs)}, orders in the plan table"
        label = f"tasks[{g}] ({group.task})" if _task_repeated(protocol, group.task) else group.task
        warnings.append(f"{label}: {size} participants do not fill whole {unit} of {m} sequences; "
                        f"{', '.join(parts)} (over-represented: {over})")
    return warnings


def _numbers(values: list[int]) -> str:
    """1-based sequence numbers: listed when few, as ranges when many."""
    return ", ".join(map(str, values)) if len(values) <= 4 else format_id_ranges(values).replace(",", ", ")


def _task_repeated(protocol: Protocol, task: str) -> bool:
    return sum(g.task == task for g in protocol.tasks) > 1


def plan_table(protocol: Protocol) -> list[dict[str, Any]]:
    """One row per set (participant, task): participant, task, sequence (1-based, as in
    `plan_warnings`), order (condition ids joined by ' -> ') and seed."""
    return [
        {"participant": a.participant, "task": a.task, "sequence": a.sequence_index + 1,
         "order": " -> ".join(a.conditions), "seed": a.seed}
        for a in assignments(protocol)
    ]


def balance(protocol: Protocol, task: str) -> dict[str, Any]:
    """How balanced the orders of ``task``'s participants are.

    ``positions``: per position (0-based list), condition id -> count; ``pairs``: ``pairs[a][b]`` =
    how often condition b directly follows a; ``participants``: how many. All conditions appear,
    with zeros.
    """
    tasks = [g.task for g in protocol.tasks]
    if task not in tasks:
        known = ", ".join(dict.fromkeys(tasks))
        raise ProtocolError([Issue(f"task {task!r}", f"not in this protocol; tasks: {known}",
                                   protocol.source_path or f"protocol {protocol.name!r}")])
    ids = [c.id for c in protocol.conditions]
    positions = [dict.fromkeys(ids, 0) for _ in ids]
    pairs = {a: {b: 0 for b in ids if b != a} for a in ids}
    rows = [a for a in assignments(protocol) if a.task == task]
    for a in rows:
        for k, c in enumerate(a.conditions):
            positions[k][c] += 1
        for x, y in itertools.pairwise(a.conditions):
            pairs[x][y] += 1
    return {"task": task, "participants": len(rows), "positions": positions, "pairs": pairs}
