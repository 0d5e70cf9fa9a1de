"""The kill-soak benchmark's protocol: a tiny copy of the demo that loads wherever it is written."""

from __future__ import annotations

from pathlib import Path

from benchmarks.kill_soak import tiny_protocol
from study.protocol import load_protocol


def test_the_tiny_protocol_loads_from_its_own_folder_with_the_demos_simulated_participants(tmp_path: Path) -> None:
    demo = load_protocol(Path(__file__).resolve().parents[1] / "protocols" / "demo.yaml")
    tiny = load_protocol(tiny_protocol(tmp_path / "elsewhere"))
    assert [(t.task, t.participants) for t in tiny.tasks] == [("cartpole", 2)]
    assert tiny.episodes.max_per_condition == 3
    assert tiny.simulated.profile == demo.simulated.profile
