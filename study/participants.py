"""The `Participant` protocol - the only way the session loop talks to a participant - and the
simulated participant that implements it with a simulated teacher and a NASA-TLX response model.

The browser interface implements the same protocol; the loop does not know which it drives.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from study.store import StoreError
from tips.agents import get_method
from tips.feedback import Feedback
from tips.tasks import Task
from tips.teachers import TeacherParams, make_teacher
from tips.teachers.tlx import ConditionExperience, TlxModelParams, TlxResponder


@dataclass(frozen=True)
class ConditionInfo:
    """What a participant is told when a condition (or the practice block) begins."""

    participant: int
    task: Task
    condition: str
    method: str
    space: str
    label: str
    instructions: str
    position: int  # 0-based position in the participant's order; -1 for practice
    n_conditions: int
    max_episodes: int
    practice: bool
    key_help: tuple[str, ...]
    keys: dict[str, tuple[int, int]]
    hold_key: str | None


@dataclass(frozen=True)
class StepView:
    """What the participant can see at one step, before the agent acts."""

    t: int
    episode: int
    obs: np.ndarray
    task: Task
    last_action: Any
    frame: np.ndarray | None = None

    @property
    def features(self) -> np.ndarray:
        """The task's feedback features of ``obs`` (computed on demand: most participants never ask)."""
        return self.task.phi(self.obs)


@dataclass(frozen=True)
class EpisodeSummary:
    """Shown to the participant after each episode (the paper showed the return)."""

    condition: str
    episode: int  # 0-based
    practice: bool
    episode_return: float
    normalised_return: float
    length: int
    feedback_rate: float
    evaluation: float | None  # the policy's own mean return, for learning methods
    episodes_left: int
    terminated: bool = False  # the task ended the episode early (the pole fell), not the time limit


@dataclass(frozen=True)
class QuestionnaireSpec:
    """Which questionnaire to give after a condition, and what the condition was like."""

    instrument: str
    scale: str
    pairwise: bool
    condition: str
    label: str
    experience: ConditionExperience


class Participant(Protocol):
    """A person at the browser or a simulated teacher.

    ``render_mode``: None, or gymnasium's render mode whose frames go into `StepView.frame`.
    ``realtime``: True when steps must take the task's step duration (a person is watching).
    ``state_dict``/``load_state_dict``: whatever must be restored for an exact resume (a person: nothing).
    """

    render_mode: str | None
    realtime: bool

    def begin_condition(self, info: ConditionInfo) -> None: ...

    def begin_episode(self, episode: int, practice: bool) -> None: ...

    def feedback(self, view: StepView) -> Feedback: ...

    def end_episode(self, summary: EpisodeSummary) -> bool: ...

    def questionnaire(self, spec: QuestionnaireSpec) -> dict[str, Any]: ...

    def episode_timing(self) -> dict[str, float]: ...

    def end_study(self) -> None: ...

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state: dict[str, Any]) -> None: ...


def derived_seed(seed: int, *words: str) -> int:
    """A 32-bit seed derived from ``seed`` and some names (stable across runs and machines)."""
    entropy = [seed, *(int.from_bytes(w.encode(), "little") % (2**63) for w in words)]
    return int(np.random.SeedSequence(entropy).generate_state(1)[0])


@dataclass
class SimulatedParticipant:
    """A simulated teacher per condition plus a TLX responder, all seeded from the participant.

    Practice episodes are action-space teleoperation. Each condition gets a fresh teacher of the
    method's kind (`tips.agents.Method.teacher`) seeded from (participant seed, condition),
    and its questionnaire a responder seeded the same way, so a condition's data never depend on
    whether an earlier condition ran in the same process. ``teacher_params`` is one teacher for
    every condition, or one per feedback space ("state", "action"): the same person's perception and
    motor parameters for teleoperation and corrective teaching in that space.
    """

    seed: int
    teacher_params: TeacherParams | Mapping[str, TeacherParams]
    tlx_params: TlxModelParams
    render_mode: str | None = None
    realtime: bool = False
    teacher: Any = field(default=None, repr=False)
    condition: str = ""

    def begin_condition(self, info: ConditionInfo) -> None:
        kind = "action_teleop" if info.practice else get_method(info.method).teacher
        self.condition = info.condition
        self.teacher = make_teacher(kind, info.task, self.params_for("action" if info.practice else info.space),
                                    derived_seed(self.seed, info.condition))

    def params_for(self, space: str) -> TeacherParams:
        """The teacher parameters of feedback ``space``."""
        if isinstance(self.teacher_params, TeacherParams):
            return self.teacher_params
        return self.teacher_params[space]

    def begin_episode(self, episode: int, practice: bool) -> None:
        self.teacher.reset()

    def feedback(self, view: StepView) -> Feedback:
        return self.teacher.feedback(view.obs, view.last_action)

    def end_episode(self, summary: EpisodeSummary) -> bool:
        go_on = self.teacher.end_episode(summary.episode_return)
        return True if summary.practice else go_on

    def questionnaire(self, spec: QuestionnaireSpec) -> dict[str, Any]:
        responder = TlxResponder(self.tlx_params, self.seed)
        return responder.respond(spec.experience, spec.scale, spec.pairwise,
                                 noise_seed=derived_seed(self.seed, spec.condition, "tlx"))

    def episode_timing(self) -> dict[str, float]:
        return {}

    def end_study(self) -> None:
        """Nothing to say goodbye to."""

    def state_dict(self) -> dict[str, Any]:
        return {"teacher": self.teacher, "condition": self.condition}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """The teacher and condition of a checkpoint; StoreError for a teacher that an older version of
        the platform saved (its parameters lack a field added since, which it would fail on later)."""
        params = getattr(state["teacher"], "params", None)
        if isinstance(params, TeacherParams):
            missing = [f.name for f in dataclasses.fields(TeacherParams) if f.name not in vars(params)]
            if missing:
                raise StoreError(
                    f"cannot resume condition {state['condition']!r}: its checkpoint holds a simulated teacher saved "
                    f"by an older version of the platform (its parameters have no {', '.join(missing)}); finish the "
                    "set with that version, or run it again as a new attempt that keeps this one "
                    "(study run --participant N --task TASK --simulated --redo)")
        self.teacher = state["teacher"]
        self.condition = state["condition"]
