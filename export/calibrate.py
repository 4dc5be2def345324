"""The goal threshold epsilon a bundle gets ("done" when d(z_t, z_goal) < epsilon; the rules are in
training/goal_threshold.py).

In order: ``--epsilon`` when given; else the threshold the checkpoint carries (calibrated at the end of training
on its validation demos); else, for a checkpoint written before checkpoints carried one, a calibration on its
validation demos when their files are readable here, with the bundle's own encoder graph. A bundle never leaves
goal detection off silently: without any of these the export is refused with the fix.
"""

from __future__ import annotations

from pathlib import Path

from hypergoal.errors import HypergoalError
from hypergoal.training.goal_threshold import HeldOutDemo, calibrate, choose_epsilon, demo_labels, describe

__all__ = ["GoalThresholdError", "calibrate", "choose_epsilon", "demo_labels", "goal_threshold",
           "require_goal_threshold"]

#: what goal.epsilon_source says for a threshold calibrated on held-out demos (carried or computed here)
FROM_DEMOS, FROM_OPTION = "held-out demos", "--epsilon"


class GoalThresholdError(HypergoalError):
    """The bundle would get no goal threshold (exit code 1)."""


def require_goal_threshold(ckpt: dict, path: Path, demos: list[HeldOutDemo], epsilon: float | None) -> None:
    """Refuse, before anything is exported, a checkpoint that yields no epsilon (see the module docstring)."""
    if epsilon is not None:
        return
    fix = "pass --epsilon E (bench/epsilon_closed_loop.py picks one from rollouts in the simulator)"
    if "goal_calibration" in ckpt:
        if ckpt["goal_calibration"] is None:
            raise GoalThresholdError(f"{path} carries no goal threshold because its training had no validation "
                                     f"demos with goal and non-goal frames to calibrate on; {fix}.")
        return
    if not demos:
        files = ", ".join(ckpt.get("data_summary", {}).get("files", [])) or "none recorded"
        raise GoalThresholdError(f"{path} carries no goal threshold (it was written before checkpoints carried one) "
                                 f"and its validation demos ({files}) are not readable here; export it from the "
                                 f"folder it was trained in or next to those files, or {fix}.")


def goal_threshold(ckpt: dict, path: Path, demos: list[HeldOutDemo], encode, epsilon: float | None,
                   joints: int, log=print) -> tuple[float, dict | None, str]:
    """(epsilon, calibration report or None, epsilon_source) for the bundle; ``encode`` maps camera images
    (B, H, W, 3) uint8 -> latents (B, Z) and is used only when the checkpoint carries no calibration."""
    require_goal_threshold(ckpt, path, demos, epsilon)
    calibration = ckpt.get("goal_calibration")
    where = "carried by the checkpoint"
    if calibration is None and demos:
        calibration, where = calibrate(encode, demos, joints), "calibrated here from their files"
    if epsilon is not None:
        log(f"goal threshold: epsilon {epsilon} as given by --epsilon")
        return float(epsilon), calibration, FROM_OPTION
    if calibration is None:
        raise GoalThresholdError(f"the validation demos of {path} hold no frames where the task is done, or none "
                                 f"where it is not, to calibrate the goal threshold on; pass --epsilon E "
                                 f"(bench/epsilon_closed_loop.py picks one from rollouts in the simulator).")
    log(f"goal threshold: epsilon {calibration['epsilon']:.4f} on {calibration['demos']} held-out demos ({where}), "
        f"{calibration['positives']} goal / {calibration['negatives']} non-goal frames: {describe(calibration)}")
    return float(calibration["epsilon"]), dict(calibration), FROM_DEMOS
