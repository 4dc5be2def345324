"""Goal threshold epsilon: "done" when the latent distance d(z_t, z_goal) < epsilon (DESIGN §2).

Calibrated on held-out demos with each demo's final frame as its goal image -- by the trainer at the end of
training on its validation demos (the checkpoint carries the result), or by the export for a checkpoint written
before checkpoints carried one. A frame is a positive when the task is done (the stored success signal) and the arm
is at rest where it ends (every joint within ``SETTLE_TOLERANCE_RAD`` of its final position): what the goal image
shows. A frame is a negative while the task is not done -- the hardest are the first frames, the arm at home as in
the goal image but the objects where the scene started. Frames in between (done, arm still on its way home) are
left out: with them as positives (a 0.05 rad tolerance) the threshold on stack sat above those first frames and the
runtime said "goal" before the arm moved. Without a stored success signal the last ``FALLBACK_TAIL`` of each demo
are the positives and its first half the negatives.

epsilon maximises balanced accuracy (mean of recall and specificity); where several thresholds tie, it is the
middle of the tied range, which leaves the widest margin on both sides. Numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SETTLE_TOLERANCE_RAD = 0.02
FALLBACK_TAIL = 0.05
#: validation demos calibrated on, spread over the split: every training file (difficulty) gets its start scenes
CALIBRATION_DEMOS = 60


@dataclass(frozen=True)
class HeldOutDemo:
    """One validation demo: images (T, H, W, 3) uint8 (as the camera gave them, or at the training resolution when
    the encoder is given those), proprio (T, J+G) [rad, opening], success (T,) bool from the stored ``rewards`` or
    None when the file has none."""

    name: str
    images: np.ndarray
    proprio: np.ndarray
    success: np.ndarray | None


def spread(names: list[str], count: int) -> list[str]:
    """``count`` names evenly spaced over ``names`` (all of them when there are fewer), in order.

    The validation split is listed file by file, so its first names are all from the first file (the easiest
    difficulty); evenly spaced ones cover every file the model was trained on."""
    if len(names) <= count:
        return list(names)
    return [names[i] for i in np.linspace(0, len(names) - 1, count).round().astype(int)]


def demo_distances(encode, demo: HeldOutDemo, batch: int = 64) -> np.ndarray:
    """d(z_t, z_final) (T,) for every frame, ``encode`` mapping images (B, H, W, 3) uint8 -> (B, Z)."""
    z = np.concatenate([encode(demo.images[i:i + batch]) for i in range(0, len(demo.images), batch)])
    return np.linalg.norm(z - z[-1], axis=1)


def demo_labels(demo: HeldOutDemo, joints: int) -> np.ndarray:
    """Per frame (T,) int8: 1 goal reached, 0 not reached, -1 left out."""
    labels = np.full(len(demo.images), -1, np.int8)
    if demo.success is None:
        tail = max(1, int(round(FALLBACK_TAIL * len(labels))))
        labels[-tail:] = 1
        labels[: len(labels) // 2] = 0
        return labels
    settled = np.max(np.abs(demo.proprio[:, :joints] - demo.proprio[-1, :joints]), axis=1) <= SETTLE_TOLERANCE_RAD
    labels[~demo.success] = 0
    labels[demo.success & settled] = 1
    return labels


def choose_epsilon(distances: np.ndarray, labels: np.ndarray) -> dict:
    """epsilon and its frame-level accuracy, recall, specificity from distances (N,) and labels (N,) in {0, 1}."""
    pos, neg = distances[labels == 1], distances[labels == 0]
    if len(pos) == 0 or len(neg) == 0:
        raise ValueError("calibration needs both goal and non-goal frames")
    candidates = np.unique(np.concatenate([pos, neg]))
    # threshold between consecutive distinct distances: d < eps counts as "done"
    cuts = np.concatenate([[candidates[0] * 0.5], (candidates[:-1] + candidates[1:]) / 2, [candidates[-1] * 1.5]])
    recall = (pos[None, :] < cuts[:, None]).mean(1)
    specificity = (neg[None, :] >= cuts[:, None]).mean(1)
    balanced = (recall + specificity) / 2
    best = np.flatnonzero(balanced >= balanced.max() - 1e-12)
    eps = float((cuts[best[0]] + cuts[best[-1]]) / 2)
    tp, tn = float((pos < eps).sum()), float((neg >= eps).sum())
    return {"epsilon": eps, "accuracy": (tp + tn) / (len(pos) + len(neg)), "recall": tp / len(pos),
            "specificity": tn / len(neg), "balanced_accuracy": float(balanced.max()),
            "positives": int(len(pos)), "negatives": int(len(neg)),
            "goal_distance_median": float(np.median(pos)), "non_goal_distance_median": float(np.median(neg))}


def calibrate(encode, demos: list[HeldOutDemo], joints: int) -> dict | None:
    """The calibration report (see :func:`choose_epsilon`) over ``demos``, or None without usable demos."""
    if not demos:
        return None
    d = np.concatenate([demo_distances(encode, demo) for demo in demos])
    y = np.concatenate([demo_labels(demo, joints) for demo in demos])
    if not ((y == 1).any() and (y == 0).any()):
        return None
    return {**choose_epsilon(d, y), "demos": len(demos)}
