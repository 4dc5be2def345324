"""Parity check: the bundle, run the way the robot runs it (onnxruntime + the numpy target MLP), against torch.

Samples are (frame t-1, frame t, a later goal frame, proprio at t-1 and t) from held-out demos, or random inputs
when the checkpoint's demos are not at hand. Compared: latents, theta (where a graph gives it: not gcbc
and not the full variant's policy graph, which keeps it inside), and the final normalised actions; the action error is also reported in joint radians (de-normalised).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from hypergoal.export.heldout import HeldOutDemo
from hypergoal.runtime.sessions import open_session
from hypergoal.runtime.target_mlp import TargetMLP
from hypergoal.training.data import DataConfig, NormStats, preprocess_frames
from hypergoal.training.models.policy import GoalPolicy

FP32_ACTION_TOLERANCE = 1e-4  # max |torch - onnx| on normalised actions for an fp32 bundle


@dataclass(frozen=True)
class ParitySamples:
    """images_prev, images, images_goal (N, H, W, 3) uint8; proprio_prev, proprio (N, J+G) raw; source."""

    images_prev: np.ndarray
    images: np.ndarray
    images_goal: np.ndarray
    proprio_prev: np.ndarray
    proprio: np.ndarray
    source: str


def make_samples(demos: list[HeldOutDemo], stats: NormStats, image_shape: tuple[int, int, int], count: int,
                 seed: int = 0) -> ParitySamples:
    """``count`` samples from ``demos`` (uniform over frames, goal a later frame), or random ones if none."""
    rng = np.random.default_rng(seed)
    if not demos:
        images = rng.integers(0, 256, (3, count, *image_shape), dtype=np.uint8)
        proprio = stats.proprio_mean + stats.proprio_std * rng.standard_normal((2, count, len(stats.proprio_mean)))
        return ParitySamples(images[0], images[1], images[2], proprio[0].astype(np.float32),
                             proprio[1].astype(np.float32), "random inputs (the training demos are not at hand)")
    picks = []
    for _ in range(count):
        demo = demos[rng.integers(len(demos))]
        t = int(rng.integers(1, len(demo.images)))
        g = int(rng.integers(t, len(demo.images)))
        picks.append((demo, t, g))
    return ParitySamples(np.stack([d.images[t - 1] for d, t, _ in picks]), np.stack([d.images[t] for d, t, _ in picks]),
                         np.stack([d.images[g] for d, _, g in picks]),
                         np.stack([d.proprio[t - 1] for d, t, _ in picks]), np.stack([d.proprio[t] for d, t, _ in picks]),
                         f"{count} frames of {len(demos)} held-out demos")


@torch.no_grad()
def torch_reference(policy: GoalPolicy, data_cfg: DataConfig, stats: NormStats, s: ParitySamples) -> dict:
    """Latents (N, Z), theta (N, P) or None, normalised actions (N, chunk * A), the training way."""
    enc = lambda images: policy.encode(torch.from_numpy(preprocess_frames(images, data_cfg)))  # noqa: E731
    z_prev, z, z_goal = enc(s.images_prev), enc(s.images), enc(s.images_goal)
    s_prev = torch.from_numpy(stats.normalize_proprio(s.proprio_prev))
    s_cur = torch.from_numpy(stats.normalize_proprio(s.proprio))
    theta = policy.theta(z, z_goal).dense().numpy() if policy.uses_theta else None
    actions = policy.act(z_prev, z, z_goal, s_prev, s_cur).flatten(1).numpy()
    return {"latent": np.concatenate([z_prev.numpy(), z.numpy(), z_goal.numpy()]), "theta": theta,
            "action": actions}


def bundle_outputs(paths: dict[str, Path], variant: str, layout, stats: NormStats, s: ParitySamples) -> dict:
    """The same quantities from the ONNX graphs and the runtime's numpy target MLP. theta is None where no graph
    gives it: gcbc, and the full variant's ``policy`` graph, which keeps theta inside (its actions are compared)."""
    sessions = {role: open_session(path) for role, path in paths.items()}
    enc = lambda images: sessions["encoder"].run(None, {"image": images})[0]  # noqa: E731
    z_prev, z, z_goal = enc(s.images_prev), enc(s.images), enc(s.images_goal)
    prop = lambda raw: sessions["proprio"].run(None, {"proprio_norm": stats.normalize_proprio(raw)})[0]  # noqa: E731
    p_prev, p = prop(s.proprio_prev), prop(s.proprio)
    theta = None
    if "hypernet" in sessions:
        theta = sessions["hypernet"].run(None, {"latent_current": z, "latent_goal": z_goal})[0]
    elif "hypernet_goal" in sessions:
        theta = sessions["hypernet_goal"].run(None, {"latent_goal": z_goal})[0]
    if theta is None:
        actions = sessions["policy"].run(None, {"latent_prev": z_prev, "latent_current": z, "latent_goal": z_goal,
                                                "proprio_embed_prev": p_prev, "proprio_embed": p})[0]
    else:
        mlp = TargetMLP(layout)
        x = np.concatenate([z_prev, z, p_prev, p], axis=1).astype(np.float32)
        actions = np.stack([mlp(theta[i], x[i]).copy() for i in range(len(x))])
    return {"latent": np.concatenate([z_prev, z, z_goal]), "theta": theta, "action": actions}


def compare(reference: dict, bundle: dict, stats: NormStats, chunk: int, joints: int) -> dict:
    """Max absolute errors: latent, theta, normalised action, and joint targets in radians."""
    diff = lambda key: float(np.max(np.abs(reference[key] - bundle[key])))  # noqa: E731
    action_err = np.abs(reference["action"] - bundle["action"]).reshape(len(bundle["action"]), chunk, -1)
    joint_err_rad = action_err[..., :joints] * stats.action_std[:joints]
    return {"latent_max_abs": diff("latent"), "theta_max_abs": None if bundle["theta"] is None else diff("theta"),
            "action_norm_max_abs": float(action_err.max()), "joint_max_abs_rad": float(joint_err_rad.max()),
            "joint_median_abs_rad": float(np.median(joint_err_rad))}
