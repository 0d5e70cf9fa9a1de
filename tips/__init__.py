"""Interactive imitation learning: TIPS, D-COACH, teleoperation, on the paper's tasks."""

__version__ = "0.1.0"
