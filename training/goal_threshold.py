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

The frames are scored under changed light as well (conditions): ``clean`` (the frames as stored), ``LEVEL`` (every
live frame of a demo degraded at the evaluation level LEVEL of ``hypergoal.perturbations``, one exposure drawn per
demo as per episode, fresh noise per frame; the goal image clean) and ``LEVEL_goal`` (the goal image degraded too,
with its own independent draw: a goal photo taken under another exposure), for each level of
``PERTURBED_LEVELS``. Only the frame degradations apply: a stored frame cannot be re-rendered from another camera
pose, so the levels' pose jitter is left out. Every draw is seeded from ``CALIBRATION_SEED``, the level and the
demo's place in the list, so a calibration is deterministic.

The rule: epsilon maximises the worst balanced accuracy (mean of recall and specificity) over the conditions of
``EPSILON_SERVES`` (clean, standard, standard with the goal photo degraded too), among thresholds below the clean
non-goal median (the bound the bundle manifest checks); where several thresholds tie, it is the middle of the tied
range, which leaves the widest margin on both sides. With only the clean condition this is the threshold of best
balanced accuracy on clean frames (:func:`choose_epsilon`). Numpy only (plus the perturbation module's OpenCV).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

import numpy as np

SETTLE_TOLERANCE_RAD = 0.02
FALLBACK_TAIL = 0.05
#: validation demos calibrated on, spread over the split: every training file (difficulty) gets its start scenes
CALIBRATION_DEMOS = 60
#: evaluation levels (config/eval/perturbations.yaml) the held-out frames are also scored at
PERTURBED_LEVELS = ("standard", "strong")
#: the conditions epsilon serves: the worst of their balanced accuracies is maximised
EPSILON_SERVES = ("clean", "standard", "standard_goal")
#: root of every calibration draw (with the level's CRC-32 and the demo's index)
CALIBRATION_SEED = 1803
#: suffix of the condition with the goal image degraded too
GOAL_SUFFIX = "_goal"


@dataclass(frozen=True)
class HeldOutDemo:
    """One validation demo: images (T, H, W, 3) uint8 (as the camera gave them, or at the training resolution when
    the encoder is given those), proprio (T, J+G) [rad, opening], success (T,) bool from the stored ``rewards`` or
    None when the file has none."""

    name: str
    images: np.ndarray
    proprio: np.ndarray
    success: np.ndarray | None


@dataclass(frozen=True)
class Degradation:
    """A camera condition applied to stored frames: ``apply(frames (T, H, W, 3) uint8, rng) -> (T, H, W, 3)
    uint8``, one draw for the whole sequence (as for one episode), per-frame noise from ``rng``."""

    name: str
    apply: Callable[[np.ndarray, np.random.Generator], np.ndarray]


def eval_degradation(level: str) -> Degradation:
    """The frame degradations of evaluation level ``level`` (``hypergoal.perturbations``; its pose jitter left
    out: a stored frame cannot be seen from another camera pose)."""
    from hypergoal import perturbations

    p = perturbations.load_level(level)

    def apply(frames: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        draw = perturbations.draw_photometric(p, rng)
        return np.stack([perturbations.degrade(frame, p, draw, rng) for frame in frames])

    return Degradation(level, apply)


def spread(names: list[str], count: int) -> list[str]:
    """``count`` names evenly spaced over ``names`` (all of them when there are fewer), in order.

    The validation split is listed file by file, so its first names are all from the first file (the easiest
    difficulty); evenly spaced ones cover every file the model was trained on."""
    if len(names) <= count:
        return list(names)
    return [names[i] for i in np.linspace(0, len(names) - 1, count).round().astype(int)]


def encode_frames(encode, images: np.ndarray, batch: int = 64) -> np.ndarray:
    """Latents (T, Z) of images (T, H, W, 3) uint8, ``encode`` mapping (B, H, W, 3) uint8 -> (B, Z)."""
    return np.concatenate([np.asarray(encode(images[i:i + batch])) for i in range(0, len(images), batch)])


def demo_distances(encode, demo: HeldOutDemo, batch: int = 64) -> np.ndarray:
    """d(z_t, z_final) (T,) for every frame, ``encode`` mapping images (B, H, W, 3) uint8 -> (B, Z)."""
    z = encode_frames(encode, demo.images, batch)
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


def _split(distances: np.ndarray, labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(goal distances sorted, non-goal distances sorted)."""
    return np.sort(distances[labels == 1]), np.sort(distances[labels == 0])


def _balanced(pos: np.ndarray, neg: np.ndarray, cuts: np.ndarray) -> np.ndarray:
    """Balanced accuracy (K,) of each threshold in ``cuts`` (d < cut counts as the goal); pos, neg sorted."""
    recall = np.searchsorted(pos, cuts, side="left") / len(pos)
    specificity = 1.0 - np.searchsorted(neg, cuts, side="left") / len(neg)
    return (recall + specificity) / 2


def metrics(distances: np.ndarray, labels: np.ndarray, epsilon: float) -> dict:
    """Frame-level accuracy, recall, specificity, balanced accuracy at ``epsilon``, the goal / non-goal frame
    counts and median distances, from distances (N,) and labels (N,) in {-1, 0, 1} (-1 left out)."""
    pos, neg = distances[labels == 1], distances[labels == 0]
    tp, tn = float((pos < epsilon).sum()), float((neg >= epsilon).sum())
    recall, specificity = tp / len(pos), tn / len(neg)
    return {"accuracy": (tp + tn) / (len(pos) + len(neg)), "recall": recall, "specificity": specificity,
            "balanced_accuracy": (recall + specificity) / 2, "positives": int(len(pos)),
            "negatives": int(len(neg)), "goal_distance_median": float(np.median(pos)),
            "non_goal_distance_median": float(np.median(neg))}


def choose_epsilon_served(conditions: dict[str, tuple[np.ndarray, np.ndarray]], serve: Sequence[str],
                          below: float | None = None) -> float:
    """The threshold that maximises the worst balanced accuracy over the ``serve`` conditions, each (distances
    (N,), labels (N,)), among thresholds below ``below`` (None: any); ties: the middle of the tied range."""
    served = [_split(*conditions[name]) for name in serve]
    if any(len(pos) == 0 or len(neg) == 0 for pos, neg in served):
        raise ValueError("calibration needs both goal and non-goal frames")
    candidates = np.unique(np.concatenate([d for pair in served for d in pair]))
    # thresholds between consecutive distinct distances: d < eps counts as "done"
    cuts = np.concatenate([[candidates[0] * 0.5], (candidates[:-1] + candidates[1:]) / 2, [candidates[-1] * 1.5]])
    if below is not None and (cuts < below).any():
        cuts = cuts[cuts < below]
    worst = np.min([_balanced(pos, neg, cuts) for pos, neg in served], axis=0)
    best = np.flatnonzero(worst >= worst.max() - 1e-12)
    eps = float((cuts[best[0]] + cuts[best[-1]]) / 2)
    if min(_balanced(pos, neg, np.array([eps]))[0] for pos, neg in served) < worst.max() - 1e-12:
        # the tied thresholds are not one range: the middle of the first run of them
        run_end = best[0] + np.argmax(np.append(np.diff(best) > 1, True))
        eps = float((cuts[best[0]] + cuts[best[run_end]]) / 2)
    return eps


def choose_epsilon(distances: np.ndarray, labels: np.ndarray) -> dict:
    """epsilon of best balanced accuracy and its frame-level accuracy, recall, specificity from distances (N,)
    and labels (N,) in {0, 1} (clean frames alone)."""
    eps = choose_epsilon_served({"clean": (distances, labels)}, ["clean"])
    return {"epsilon": eps, **metrics(distances, labels, eps)}


def _rng(level: str, demo: int, role: int) -> np.random.Generator:
    """The draws of one demo under one level: role 0 the live frames, 1 the goal image."""
    return np.random.default_rng([CALIBRATION_SEED, zlib.crc32(level.encode()), demo, role])


def condition_distances(encode, demos: Iterable[HeldOutDemo], joints: int,
                        degradations: Sequence[Degradation] = ()) -> tuple[dict, int]:
    """({condition: (distances (N,), labels (N,))}, demos scored): the clean frames and, per degradation, the
    degraded live frames against the clean goal (``NAME``) and against the goal degraded with its own draw
    (``NAME_goal``); demos one at a time, so only one demo's frames are held."""
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    count = 0
    for index, demo in enumerate(demos):
        labels = demo_labels(demo, joints)
        z = encode_frames(encode, demo.images)
        parts.setdefault("clean", []).append((np.linalg.norm(z - z[-1], axis=1), labels))
        for deg in degradations:
            z_live = encode_frames(encode, deg.apply(demo.images, _rng(deg.name, index, 0)))
            z_goal = encode_frames(encode, deg.apply(demo.images[-1:], _rng(deg.name, index, 1)))[0]
            parts.setdefault(deg.name, []).append((np.linalg.norm(z_live - z[-1], axis=1), labels))
            parts.setdefault(deg.name + GOAL_SUFFIX, []).append((np.linalg.norm(z_live - z_goal, axis=1), labels))
        count += 1
    return {name: (np.concatenate([d for d, _ in p]), np.concatenate([y for _, y in p]))
            for name, p in parts.items()}, count


def calibrate(encode, demos: Iterable[HeldOutDemo], joints: int,
              levels: Sequence[str | Degradation] = PERTURBED_LEVELS,
              serve: Sequence[str] = EPSILON_SERVES) -> dict | None:
    """The calibration report over ``demos``, or None without usable demos.

    ``encode`` maps the demos' images (B, H, W, 3) uint8 -> latents (B, Z). ``levels``: evaluation level names
    (or :class:`Degradation` objects) the frames are also scored at; ``serve``: the conditions epsilon serves
    (those not scored are dropped: with ``levels=()`` epsilon serves the clean frames alone). The report: epsilon
    and the clean frames' figures at it (:func:`metrics`), ``demos``, ``rule`` (the conditions served, in words),
    ``serves``, ``epsilon_clean_only`` (the threshold the clean frames alone would give) and ``perturbed``
    {condition: figures at epsilon} for every degraded condition."""
    degradations = [lv if isinstance(lv, Degradation) else eval_degradation(lv) for lv in levels]
    conditions, count = condition_distances(encode, demos, joints, degradations)
    if count == 0:
        return None
    d, y = conditions["clean"]
    if not ((y == 1).any() and (y == 0).any()):
        return None
    served = [name for name in serve if name in conditions] or ["clean"]
    clean_only = choose_epsilon(d, y)
    bound = clean_only["non_goal_distance_median"]
    eps = choose_epsilon_served(conditions, served, below=bound) if served != ["clean"] else clean_only["epsilon"]
    report = {"epsilon": eps, **metrics(d, y, eps), "demos": count,
              "rule": "epsilon maximises the worst balanced accuracy of " + ", ".join(served)
                      + " (below the clean non-goal median)",
              "serves": served, "epsilon_clean_only": clean_only["epsilon"]}
    if degradations:
        report["perturbed"] = {name: metrics(*conditions[name], eps) for name in conditions if name != "clean"}
    return report


def describe(report: dict) -> str:
    """The report's accuracy and recall per condition in one line, for the trainer's and the export's logs."""
    def pair(figures: dict) -> str:
        return f"accuracy {figures['accuracy']:.3f}, recall {figures['recall']:.3f}"

    text = f"clean {pair(report)}"
    perturbed = report.get("perturbed") or {}
    for name, figures in perturbed.items():
        if name.endswith(GOAL_SUFFIX):
            continue
        text += f"; {name} {pair(figures)}"
        if name + GOAL_SUFFIX in perturbed:
            text += f" (goal photo {name} too: {pair(perturbed[name + GOAL_SUFFIX])})"
    if not perturbed:
        text += " (clean frames only)"
    return text
