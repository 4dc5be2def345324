"""The robustness grid of issue 18: which cells ``hypergoal-grid --robustness`` runs for a model and the bars
``bench/robustness_table.py`` judges them by (the one place these numbers live).

A cell is (row, difficulty): a row is the policy's camera at one level of config/eval/perturbations.yaml (clean,
``mild``, ``standard``, ``strong``), or a level with the goal photo taken under another exposure too (its own draw
of the same level, ``--perturb-goal``). Each report also carries ``bundle_sha256``, the sha256 of the bundle's
``SHA256SUMS`` (which covers every file), so a report is known to be of the bundle shipped now and not of one it
replaced.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from hypergoal.digests import DIGESTS_NAME, sha256_file
from hypergoal.perturbations import Perturb, parse_perturb
from hypergoal.runtime.goal import MODELS_INDEX, models_dir

#: where the robustness reports go, under the results folder (docs/results/robustness/...)
ROBUSTNESS_FOLDER = "robustness"
ROBUSTNESS_DIFFICULTIES = ("d0", "d2")
ROBUSTNESS_EPISODES = 50


@dataclass(frozen=True)
class Row:
    """One row of the robustness table: its label and the ``--perturb`` / ``--perturb-goal`` SPECs it runs."""

    label: str
    perturb: str
    perturb_goal: str = "none"

    def perturbations(self) -> tuple[Perturb, Perturb]:
        return parse_perturb(self.perturb), parse_perturb(self.perturb_goal)


ROWS = (Row("clean", "none"), Row("mild", "camera:mild"), Row("standard", "camera"), Row("strong", "camera:strong"),
        Row("standard, goal photo perturbed", "camera", "camera"),
        Row("strong, goal photo perturbed", "camera:strong", "camera:strong"))


@dataclass(frozen=True)
class Bar:
    """An issue bar: ``metric`` (a report key: success_rate, detection_accuracy) at least ``minimum`` in every cell
    of ``row`` at ``difficulties``."""

    label: str
    metric: str
    minimum: float
    row: str
    difficulties: tuple[str, ...]


BARS = (Bar("standard d0 ≥ 0.95", "success_rate", 0.95, "standard", ("d0",)),
        Bar("standard d2 ≥ 0.85", "success_rate", 0.85, "standard", ("d2",)),
        Bar("strong d0 ≥ 0.85", "success_rate", 0.85, "strong", ("d0",)),
        Bar("detection, standard ≥ 0.95", "detection_accuracy", 0.95, "standard", ROBUSTNESS_DIFFICULTIES),
        Bar("detection, standard, goal photo ≥ 0.95", "detection_accuracy", 0.95,
            "standard, goal photo perturbed", ROBUSTNESS_DIFFICULTIES),
        Bar("detection, strong ≥ 0.85", "detection_accuracy", 0.85, "strong", ROBUSTNESS_DIFFICULTIES),
        Bar("detection, strong, goal photo ≥ 0.85", "detection_accuracy", 0.85, "strong, goal photo perturbed",
            ROBUSTNESS_DIFFICULTIES))


def row_of(perturb: str, perturb_goal: str) -> Row | None:
    """The row a report of these (canonical) SPECs fills; None for a perturbation the grid does not run."""
    return next((r for r in ROWS if (r.perturb, r.perturb_goal) == (perturb, perturb_goal)), None)


def bundle_sha256(bundle: Path | str) -> str:
    """The bundle's fingerprint: the sha256 of its ``SHA256SUMS``."""
    return sha256_file(Path(bundle) / DIGESTS_NAME)


def shipped_tasks() -> list[str]:
    """The tasks models/index.yaml ships bundles for, in its order."""
    path = models_dir() / MODELS_INDEX
    index = yaml.safe_load(path.read_text()) if path.is_file() else None
    return [task for task, variants in (index or {}).items() if variants]
