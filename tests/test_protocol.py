"""The protocol schema: shipped protocols, located error messages, hash and diff, teacher variation."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from study.protocol import (
    ProtocolError,
    format_id_ranges,
    list_protocols,
    load_protocol,
    parse_id_ranges,
    parse_protocol,
    protocol_diff,
)
from tips.teachers import TeacherParams

PROTOCOLS = Path(__file__).resolve().parents[1] / "protocols"

# Line numbers matter: the tests below point at them.
MINIMAL = """\
name: t
seed: 1
conditions:
  - id: tips
    method: tips
    space: state
    label: Teach
  - id: dcoach
    method: dcoach
    space: action
    label: Correct
tasks:
  - task: cartpole
    participants: 4
  - task: reacher
    participants: 2
episodes:
  max_per_condition: 5
simulated:
  teacher: {reaction_delay: 2}
  variation:
    feedback_probability: [0.6, 0.9]
    reaction_delay: [1, 3]
"""


def write(tmp_path: Path, text: str, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def error_of(tmp_path: Path, text: str) -> tuple[str, str]:
    """(the error message, the file path as it appears in it)."""
    path = write(tmp_path, text)
    with pytest.raises(ProtocolError) as info:
        load_protocol(path)
    return str(info.value), str(path)


def edit(old: str, new: str) -> str:
    assert old in MINIMAL, old
    return MINIMAL.replace(old, new, 1)


# --------------------------------------------------------------------------- shipped protocols


def test_shipped_protocols_load():
    paper = load_protocol(PROTOCOLS / "tips-corl2020.yaml")
    assert paper.participant_ids() == list(range(1, 23))
    assert [paper.group_of(p).task for p in (1, 8, 9, 16, 17, 22)] == [
        "cartpole", "cartpole", "reacher", "reacher", "lunarlander", "lunarlander"]
    assert [c.id for c in paper.conditions] == ["teleop_action", "teleop_state", "dcoach", "tips"]
    assert [c.method for c in paper.conditions] == ["teleop_action", "teleop_state", "dcoach", "tips"]
    assert paper.episodes.max_per_condition == 50 and paper.counterbalancing == "williams"
    assert paper.questionnaire.tlx.scale == "raw10" and not paper.questionnaire.tlx.pairwise
    assert paper.make_task(17).name == "lunarlander" and paper.make_task(9).n_explore == 10_000
    assert paper.data_dir == "data/tips-corl2020"
    assert paper.analysis.gail_timesteps == {"cartpole": 80_000, "reacher": 180_000, "lunarlander": 250_000}

    demo = load_protocol(PROTOCOLS / "demo.yaml")
    assert [c.id for c in demo.conditions] == [c.id for c in paper.conditions]
    assert demo.episodes.max_per_condition <= 10
    assert demo.make_task(5).name == "reacher" and demo.make_task(5).n_explore < 10_000

    listed = list_protocols(PROTOCOLS)
    assert {p.name for p, _ in listed} >= {"tips-corl2020.yaml", "demo.yaml"}
    assert not [p for p, result in listed if isinstance(result, ProtocolError)]


def test_participant_ids_counts_ranges_and_lists():
    p = parse_protocol(MINIMAL)
    assert p.participant_ids() == [1, 2, 3, 4, 5, 6]
    assert [p.group_of(i).task for i in (4, 5)] == ["cartpole", "reacher"]
    p = parse_protocol(edit("participants: 4", "participants: '10-12,20'").replace(
        "participants: 2", "participants: [3, 1]"))
    assert p.participant_ids() == [1, 3, 10, 11, 12, 20]
    # a count continues after the largest id so far
    p = parse_protocol(edit("participants: 4", "participants: '5-8'"))
    assert p.group_ids(1) == [9, 10]
    assert parse_id_ranges("1-3, 7") == [1, 2, 3, 7] and format_id_ranges([7, 1, 2, 3]) == "1-3,7"
    with pytest.raises(ProtocolError, match=r"participant 99: not in this protocol; valid ids: 1-6"):
        parse_protocol(MINIMAL).group_of(99)
    with pytest.raises(ProtocolError, match=r"did you mean 'tips'"):
        parse_protocol(MINIMAL).condition("tps")


def test_defaults_and_source():
    p = parse_protocol(MINIMAL, "x.yaml")
    assert p.data_dir == "data/t" and p.episodes.evaluation_rollouts == 10 and p.episodes.practice == 1
    assert p.analysis.success_threshold == 0.4 and p.analysis.bc_epochs == 200
    assert p.texts.welcome and p.source_text == MINIMAL and p.source_path is None
    canonical = p.canonical()
    json.dumps(canonical)
    assert "source_text" not in canonical and "source_path" not in canonical
    assert canonical["tasks"][1]["participants"] == "5-6"


# --------------------------------------------------------------------------- located errors


def test_typo_in_key_gives_position_path_and_suggestion(tmp_path):
    msg, path = error_of(tmp_path, edit("  max_per_condition: 5", "  max_episodes_per_condition: 5"))
    assert msg.startswith(f"{path}:18:3: episodes.max_episodes_per_condition: unknown field "
                          "'max_episodes_per_condition'; did you mean 'max_per_condition'? allowed: ")
    assert "evaluation_rollouts" in msg and "\n" not in msg


def test_wrong_type(tmp_path):
    msg, path = error_of(tmp_path, edit("seed: 1", "seed: abc"))
    assert msg == f"{path}:2:7: seed: got text 'abc'; expected an integer in [0, 9223372036854775807]"
    msg, _ = error_of(tmp_path, edit("label: Teach", "label: 12"))
    assert ":7:12: conditions[0].label: got 12; expected text" in msg


def test_negative_and_out_of_range_values(tmp_path):
    msg, path = error_of(tmp_path, edit("max_per_condition: 5", "max_per_condition: -2"))
    assert msg == f"{path}:18:22: episodes.max_per_condition: -2 is out of range; allowed: an integer in [1, 1000]"
    msg, _ = error_of(tmp_path, MINIMAL + "analysis:\n  success_threshold: 1.5\n")
    assert ":25:22: analysis.success_threshold: 1.5 is out of range; allowed: a number in [0, 1]" in msg


def test_bad_literal_suggests(tmp_path):
    msg, _ = error_of(tmp_path, MINIMAL + "counterbalancing: wiliams\n")
    assert ":24:19: counterbalancing: 'wiliams' is not allowed; did you mean 'williams'? " \
           "allowed: williams, full, fixed, random" in msg


def test_bad_task_override_located_at_its_line(tmp_path):
    text = edit("    participants: 4\n", "    participants: 4\n    overrides:\n      error_constant: -1\n")
    msg, path = error_of(tmp_path, text)
    assert msg == f"{path}:16:23: tasks[0].overrides.error_constant: -1 is out of range; allowed: a number in (0, 100]"
    text = edit("    participants: 4\n", "    participants: 4\n    overrides:\n      eror_constant: 1\n")
    msg, _ = error_of(tmp_path, text)
    assert ":16:7: tasks[0].overrides.eror_constant: unknown task field 'eror_constant'; " \
           "did you mean 'error_constant'?" in msg
    msg, _ = error_of(tmp_path, edit("task: reacher", "task: reachr"))
    assert ":15:11: tasks[1].task: unknown task 'reachr'; did you mean 'reacher'?" in msg


def test_bad_teacher_parameter(tmp_path):
    msg, path = error_of(tmp_path, edit("{reaction_delay: 2}", "{reaction_delay: -1}"))
    assert msg == f"{path}:20:29: simulated.teacher.reaction_delay: -1 is out of range; allowed: an integer in [0, 100]"
    msg, _ = error_of(tmp_path, edit("{reaction_delay: 2}", "{reaction_dealy: 2}"))
    assert ":20:13: simulated.teacher.reaction_dealy: unknown teacher parameter 'reaction_dealy'; " \
           "did you mean 'reaction_delay'?" in msg
    msg, _ = error_of(tmp_path, edit("reaction_delay: [1, 3]", "reaction_delay: [1.5, 3]"))
    assert ":23:21: simulated.variation.reaction_delay: " in msg and "two integers" in msg
    msg, _ = error_of(tmp_path, edit("[0.6, 0.9]", "[0.9, 0.6]"))
    assert "simulated.variation.feedback_probability" in msg and "low <= high" in msg
    msg, _ = error_of(tmp_path, edit("[0.6, 0.9]", "[0.6, 1.2]"))
    assert "simulated.variation.feedback_probability: bound 1.2 is not allowed" in msg


def test_method_space_mismatch(tmp_path):
    msg, path = error_of(tmp_path, edit("    space: state", "    space: action"))
    assert msg == (f"{path}:6:12: conditions[0].space: method 'tips' works in state space, not 'action'; "
                   "expected space: state")


def test_duplicate_condition_ids(tmp_path):
    msg, path = error_of(tmp_path, edit("  - id: dcoach", "  - id: tips"))
    assert msg.startswith(f"{path}:8:9: conditions[1].id: duplicate condition id 'tips' (also conditions[0])")


def test_colliding_participant_ids(tmp_path):
    # the same ids in two groups of one task collide; in groups of different tasks they are people doing both
    msg, path = error_of(tmp_path, edit("task: reacher", "task: cartpole").replace("participants: 2",
                                                                                   "participants: '3-5'"))
    assert msg.startswith(f"{path}:16:19: tasks[1].participants: ids 3-4 are also given to tasks[0] "
                          "(cartpole, ids 1-4); expected each participant once per task")
    msg, _ = error_of(tmp_path, edit("participants: 2", "participants: 0"))
    assert "tasks[1].participants: 0 is out of range" in msg


def test_missing_required_field_and_several_errors(tmp_path):
    msg, path = error_of(tmp_path, edit("    label: Correct\n", ""))
    assert msg == f"{path}:8:5: conditions[1].label: missing required field; expected text"
    msg, _ = error_of(tmp_path, edit("seed: 1", "seed: -1").replace("space: action", "space: actoin"))
    lines = msg.splitlines()
    assert len(lines) == 2 and ":2:7: seed:" in lines[0] and ":10:12: conditions[1].space:" in lines[1]


def test_yaml_syntax_empty_and_non_mapping(tmp_path):
    msg, path = error_of(tmp_path, edit("seed: 1", "seed: [1"))
    assert msg.startswith(f"{path}:3:11: YAML syntax error: ") and "line 2, column 7" in msg
    msg, path = error_of(tmp_path, "# only a comment\n")
    assert msg.startswith(f"{path}:1:1: the protocol is empty; expected a mapping with at least: name, seed")
    msg, _ = error_of(tmp_path, "- a\n- b\n")
    assert "the top level is a list" in msg and "expected a mapping" in msg
    msg, _ = error_of(tmp_path, MINIMAL + "seed: 2\n")
    assert ":24:1: seed: duplicate key 'seed' (first at line 2)" in msg
    msg, _ = error_of(tmp_path, MINIMAL + "source_text: x\n")
    assert ":24:1: source_text: unknown field 'source_text'" in msg


def test_missing_file():
    with pytest.raises(ProtocolError, match="nope.yaml: cannot read the protocol"):
        load_protocol("nope.yaml")


# --------------------------------------------------------------------------- hash and diff

REORDERED = """\
# the same study, written differently
seed: 1            # keys in another order, comments, flow style, explicit defaults
name: "t"
simulated:
  variation: {reaction_delay: [1, 3], feedback_probability: [0.60, 0.9]}
  teacher:
    reaction_delay: 2
episodes: {max_per_condition: 5, practice: 1}
tasks:
  - {participants: 4, task: cartpole}
  - {task: reacher, participants: '5-6'}
conditions:
  - {label: Teach, space: state, method: tips, id: tips}
  - {id: dcoach, method: dcoach, space: action, label: Correct}
counterbalancing: williams
"""


def test_hash_stable_under_layout_changed_by_values():
    a, b = parse_protocol(MINIMAL), parse_protocol(REORDERED)
    assert a.hash() == b.hash() and len(a.hash()) == 64
    assert protocol_diff(a.canonical(), b.canonical()) == []
    c = parse_protocol(edit("max_per_condition: 5", "max_per_condition: 6"))
    assert c.hash() != a.hash()
    assert protocol_diff(a.canonical(), c.canonical()) == ["episodes.max_per_condition"]


def test_protocol_diff_lists_exactly_the_changed_paths():
    a = parse_protocol(MINIMAL)
    text = (edit("    participants: 2\n", "    participants: 2\n    overrides:\n      error_constant: 0.01\n")
            .replace("[0.6, 0.9]", "[0.5, 0.9]"))
    b = parse_protocol(text)
    assert protocol_diff(a.canonical(), b.canonical()) == [
        "tasks[1].overrides.error_constant", "simulated.variation.feedback_probability[0]"]
    old = {"x": 1, "l": [1, 2], "d": {"a": 1}}
    new = {"x": 1.0, "l": [1], "d": {"b": 1}, "n": None}
    assert protocol_diff(old, new) == ["x", "l[1]", "d.a", "d.b", "n"]


# --------------------------------------------------------------------------- teacher variation


def test_teacher_params_variation_is_seeded_and_within_range():
    p = parse_protocol(MINIMAL)
    draws = [p.teacher_params(1, seed) for seed in range(50)]
    assert all(isinstance(t, TeacherParams) for t in draws)
    assert p.teacher_params(1, 7) == p.teacher_params(1, 7)
    assert all(0.6 <= t.feedback_probability <= 0.9 for t in draws)
    assert all(isinstance(t.reaction_delay, int) and 1 <= t.reaction_delay <= 3 for t in draws)
    assert {t.reaction_delay for t in draws} == {1, 2, 3}
    assert len({t.feedback_probability for t in draws}) == 50
    assert all(t.error_probability == TeacherParams().error_probability for t in draws)  # not varied
    assert p.teacher_params(1, 7) != p.teacher_params(2, 7)
    with pytest.raises(ProtocolError, match="not in this protocol"):
        p.teacher_params(99, 7)
