"""hypergoal-export's work: checkpoint -> ONNX graphs -> parity check -> epsilon -> manifest, all or nothing.

Everything is written into a staging folder next to ``--out``; only when every check passed is it moved into
place, so a failed export leaves no bundle (and an existing one untouched unless ``--force`` replaced it).
"""

from __future__ import annotations

import datetime
import math
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from hypergoal.config import load_sim_config
from hypergoal.digests import signing_key
from hypergoal.errors import HypergoalError
from hypergoal.export import calibrate, parity
from hypergoal.export.graphs import FULL_PRECISION, build_graph
from hypergoal.export.heldout import load_held_out, parity_demos, training_env
from hypergoal.frame_stats import blur_sigma_at_camera, summarise
from hypergoal.export.onnx_io import (DEFAULT_OPSET, example_inputs, export_graph, graph_io_spec,
                                     store_weights_fp16)
from hypergoal.manifest import (CONDITIONING, DEFAULT_ENSEMBLE_DECAY, DEFAULT_GOAL_HOLD_TICKS, FORMAT_VERSION,
                                VARIANT_GRAPHS, BundleError, sha256_file, write_manifest)
from hypergoal.robot import RobotDescription, load_robot
from hypergoal.runtime.sessions import open_session
from hypergoal.training.checkpoint import load_checkpoint
from hypergoal.training.config import TrainConfig
from hypergoal.training.data import NormStats
from hypergoal.training.goal_threshold import CALIBRATION_DEMOS
from hypergoal.training.trainer import build_policy

PARITY_SAMPLES = 64
#: --int8 refuses a bundle whose joint targets move further than this from the fp32 model's [rad]
INT8_MAX_JOINT_ERROR_RAD = 0.01
#: --fp16 (weights stored as float16, computed in float32) refuses a bundle whose joint targets move further [rad]
FP16_MAX_JOINT_ERROR_RAD = 0.005
#: the graphs whose weights --int8 and --fp16 shrink (the encoder's are few, and its pixels feed goal detection)
SHRUNK_ROLES = ("hypernet", "hypernet_goal", "policy")


class ExportError(HypergoalError):
    """The checkpoint cannot be exported, or the exported bundle failed its checks (exit code 1)."""


@dataclass(frozen=True)
class ExportResult:
    out: Path
    variant: str
    parity: dict
    calibration: dict | None
    epsilon: float | None
    files: dict[str, int]  # name -> bytes
    seconds: float


def _check_out(out: Path, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise ExportError(f"--out {out} is a file; give a folder for the bundle.")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise ExportError(f"--out {out} is not empty; pass --force to replace it or choose another folder.")


def _source_image_shape(envs: list[dict]) -> tuple[int, int, int]:
    for env in envs:
        size = env.get("image_size")
        if isinstance(size, (list, tuple)) and len(size) == 2:
            return int(size[0]), int(size[1]), 3
    cam = load_sim_config().camera
    return cam.height_px, cam.width_px, 3


def _resize_factor(cfg: TrainConfig, image_shape: tuple[int, int, int]) -> int:
    crop = cfg.data.crop_px
    height, width = (crop[2], crop[3]) if crop else image_shape[:2]
    size = cfg.data.image_size_px
    if height != width or height % size:
        raise ExportError(f"the encoder graph resizes by whole block means, but the {height}x{width} camera image "
                          f"(after crop) is not a whole multiple of the {size} px training size; retrain with a "
                          f"crop_px or image_size_px that divides it.")
    return height // size


def _load_policy(ckpt: dict, path: Path):
    cfg = TrainConfig.from_dict(ckpt["config"])
    if ckpt.get("variant", cfg.model.variant) != cfg.model.variant:
        raise ExportError(f"{path} names variant {ckpt.get('variant')!r} but its config says "
                          f"{cfg.model.variant!r}; the checkpoint is inconsistent, retrain it.")
    try:
        policy = build_policy(cfg, ckpt["dims"])
        policy.load_state_dict(ckpt["state_dict"])
        stats = NormStats.from_dict(ckpt["norm_stats"])
    except (KeyError, RuntimeError, TypeError) as err:
        raise ExportError(f"{path} does not hold the weights its config describes ({type(err).__name__}); "
                          f"give a checkpoint written by hypergoal-train.") from err
    return cfg, policy.eval(), stats


def _quantize(path: Path) -> None:
    """int8 weights for every MatMul/Gemm but those reading a :data:`FULL_PRECISION` initializer."""
    import onnx
    from onnxruntime.quantization import QuantType, quantize_dynamic

    keep = [n.name for n in onnx.load(str(path), load_external_data=False).graph.node
            if any(name in FULL_PRECISION for name in n.input)]
    tmp = path.with_name(path.stem + ".int8.onnx")
    quantize_dynamic(str(path), str(tmp), weight_type=QuantType.QInt8, nodes_to_exclude=keep)
    os.replace(tmp, path)


def _robot_section(robot: RobotDescription) -> dict:
    return {"name": robot.name, "joint_names": list(robot.joint_names),
            "joint_lower_rad": robot.joint_lower_rad.tolist(), "joint_upper_rad": robot.joint_upper_rad.tolist(),
            "joint_velocity_max_rad_s": robot.joint_velocity_max_rad_s.tolist(), "gripper_range": [0.0, 1.0]}


def latent_distance_max(policy, latents: np.ndarray) -> float:
    """An upper bound on the distance between two latents: the manifest's bound on epsilon when no calibration is at
    hand (at or above it every frame would count as the goal).

    The encoder ends in a LayerNorm (gain g): every latent is g * n + b with n of zero mean and unit variance over
    its Z values, so ||n|| <= sqrt(Z) and two latents lie at most 2 sqrt(Z) max|g| apart. An encoder without that
    final LayerNorm gets the largest distance between the rows of ``latents`` (N, Z) it produced at export.
    """
    norm = getattr(policy.encoder, "norm", None)
    if isinstance(norm, torch.nn.LayerNorm):
        gain = 1.0 if norm.weight is None else float(norm.weight.detach().abs().max())
        return 2.0 * float(np.sqrt(norm.normalized_shape[-1])) * gain
    z = latents.astype(np.float64)
    squared = np.sum(z * z, axis=1)
    gram = squared[:, None] + squared[None, :] - 2.0 * z @ z.T
    return float(np.sqrt(max(float(gram.max()), 0.0)))


def camera_section(cfg: TrainConfig, frames_from: list, held_out: bool, log=print,
                   tasks: list[str] | tuple[str, ...] = ()) -> dict | None:
    """The manifest's ``camera`` section (``hypergoal.frame_stats``) from the held-out demos' frames, widened by the
    photometric augmentation ``cfg`` trained with; its source names the demos' ``tasks``; None (with a warning)
    when there are no frames."""
    if not frames_from:
        log("warning: the bundle gets no camera statistics (no held-out frames); hypergoal-run's camera check will "
            "detect only a frozen camera; add them with python -m hypergoal.export.upgrade --camera-frames")
        return None
    where = "held-out validation demos" if held_out else "validation demos the checkpoint carries (not consecutive)"
    frames = sum(len(d.images) for d in frames_from)
    camera_side_px = cfg.data.crop_px[2] if cfg.data.crop_px is not None else frames_from[0].images.shape[1]
    of_tasks = f" ({', '.join(tasks)})" if tasks else ""
    return summarise([d.images for d in frames_from],
                     source=f"{frames} frames of {len(frames_from)} {where}{of_tasks}",
                     brightness=cfg.augment_brightness, contrast=cfg.augment_contrast,
                     pixel_noise_std=cfg.augment_pixel_noise_std, white_balance=cfg.augment_white_balance,
                     blur_sigma_camera_px=blur_sigma_at_camera(cfg.augment_blur_sigma_px, camera_side_px,
                                                               cfg.data.image_size_px))


def export_bundle(checkpoint: Path | str, out: Path | str, *, int8: bool = False, fp16: bool = False,
                  opset: int = DEFAULT_OPSET, force: bool = False, dynamo: bool = False, epsilon: float | None = None,
                  robot: str = "panda", int8_max_error_rad: float = INT8_MAX_JOINT_ERROR_RAD,
                  sign_key: Path | str | None = None, log=print) -> ExportResult:
    """Export ``checkpoint`` to the bundle folder ``out`` (see the module docstring); raises on any failure.
    ``int8`` quantises the weights of :data:`SHRUNK_ROLES` dynamically, ``fp16`` stores them as float16 (about half
    the file, computed in float32); either is refused when it moves the joint targets beyond its bound.
    ``sign_key`` (a PEM Ed25519 private key) signs the bundle's digest list (``hypergoal-run --trust``)."""
    start = time.monotonic()
    checkpoint, out = Path(checkpoint), Path(out)
    sign_key = None if sign_key is None else Path(sign_key)
    if sign_key is not None:
        signing_key(sign_key)  # a missing or wrong key fails before the export's work, not after it
    if epsilon is not None and not (math.isfinite(epsilon) and epsilon > 0):
        raise ExportError(f"--epsilon must be a positive number, got {epsilon}; give the goal threshold on the latent "
                          f"distance (docs/bundle.md has its bound).")
    if int8 and fp16:
        raise ExportError("--int8 and --fp16 are two ways to shrink the same weights; pass one of them.")
    _check_out(out, force)
    ckpt = load_checkpoint(checkpoint)
    cfg, policy, stats = _load_policy(ckpt, checkpoint)
    variant = cfg.model.variant
    arm = load_robot(robot)
    if stats.action_mean.shape[0] != arm.n_joints + 1:
        raise ExportError(f"the model acts on {stats.action_mean.shape[0]} values but the {arm.name} arm takes "
                          f"{arm.n_joints} joint targets + 1 gripper command; export for the arm it was trained on.")
    if stats.proprio_mean.shape[0] != arm.n_joints + 1:
        raise ExportError(f"the model reads {stats.proprio_mean.shape[0]} proprioception values but the {arm.name} "
                          f"arm reports {arm.n_joints} joint positions + 1 gripper opening; retrain it on data of "
                          f"that arm.")
    summary = ckpt.get("data_summary", {})
    envs = training_env(summary)
    demos = load_held_out(summary, cfg.data, CALIBRATION_DEMOS)
    calibrate.require_goal_threshold(ckpt, checkpoint, demos, epsilon)
    parity_from = parity_demos(ckpt, checkpoint, demos, log)
    image_shape = parity_from[0].images.shape[1:] if parity_from else _source_image_shape(envs)
    tasks = sorted({e["task"] for e in envs if "task" in e})
    camera = camera_section(cfg, parity_from, bool(demos), log, tasks=tasks)
    factor = _resize_factor(cfg, image_shape)

    staging = out.parent / f".{out.name}.partial-{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    try:
        torch.set_num_threads(1)
        dims = {"image_shape": image_shape, "latent_dim": cfg.model.latent_dim, "proprio_dim": stats.proprio_mean.size,
                "proprio_embed_dim": cfg.model.proprio_embed_dim}
        meta = {"hypergoal.format_version": FORMAT_VERSION, "hypergoal.variant": variant,
                "hypergoal.latent_dim": cfg.model.latent_dim, "hypergoal.chunk": cfg.data.chunk,
                "hypergoal.action_dim": stats.action_mean.size, "hypergoal.checkpoint_sha256": sha256_file(checkpoint)}
        if policy.uses_theta:
            meta["hypergoal.theta_size"] = policy.layout.size
        graphs, fp32_paths = {}, {}
        roles = VARIANT_GRAPHS[variant]
        for role in roles:
            path = staging / f"{role}.onnx"
            module = build_graph(role, policy, crop_px=cfg.data.crop_px, factor=factor)
            export_graph(module, role, example_inputs(role, **dims), path, opset=opset, metadata=meta, dynamo=dynamo)
            fp32_paths[role] = path
        samples = parity.make_samples(parity_from, stats, image_shape, PARITY_SAMPLES)
        reference = parity.torch_reference(policy, cfg.data, stats, samples)
        layout = policy.layout if policy.uses_theta else None
        report = {"samples": samples.source,
                  "fp32": parity.compare(reference, parity.bundle_outputs(fp32_paths, variant, layout, stats, samples),
                                         stats, cfg.data.chunk, arm.n_joints)}
        log(f"parity fp32 ({samples.source}): latent {report['fp32']['latent_max_abs']:.2e}, theta "
            f"{report['fp32']['theta_max_abs'] if report['fp32']['theta_max_abs'] is None else format(report['fp32']['theta_max_abs'], '.2e')}, "
            f"action {report['fp32']['action_norm_max_abs']:.2e} (normalised), "
            f"joints {report['fp32']['joint_max_abs_rad']:.2e} rad max")
        if not report["fp32"]["action_norm_max_abs"] <= parity.FP32_ACTION_TOLERANCE:
            raise ExportError(f"the fp32 bundle's actions differ from torch by {report['fp32']['action_norm_max_abs']:.2e}"
                              f" (normalised; the limit is {parity.FP32_ACTION_TOLERANCE:.0e}); no bundle was written, "
                              f"report this with the checkpoint.")
        shrunk = {role for role in roles if role in SHRUNK_ROLES} if int8 or fp16 else set()
        if shrunk:
            kind, limit = ("int8", int8_max_error_rad) if int8 else ("fp16", FP16_MAX_JOINT_ERROR_RAD)
            shrink = _quantize if int8 else store_weights_fp16
            for role in shrunk:
                shrink(fp32_paths[role])
            report[kind] = parity.compare(reference, parity.bundle_outputs(fp32_paths, variant, layout, stats, samples),
                                          stats, cfg.data.chunk, arm.n_joints)
            report[kind]["limit_joint_max_abs_rad"] = limit
            log(f"parity {kind}: joints {report[kind]['joint_max_abs_rad']:.2e} rad max, "
                f"{report[kind]['joint_median_abs_rad']:.2e} rad median (limit {limit} rad max)")
            if not report[kind]["joint_max_abs_rad"] <= limit:
                what = "int8 quantisation" if int8 else "float16 weights"
                raise ExportError(f"{what} moves joint targets by up to {report[kind]['joint_max_abs_rad']:.3f} rad, "
                                  f"more than the {limit} rad allowed; export in fp32 (without --{kind}) instead.")

        encoder = open_session(fp32_paths["encoder"])
        eps, calibration, eps_source = calibrate.goal_threshold(
            ckpt, checkpoint, demos, lambda im: encoder.run(None, {"image": im})[0], epsilon, arm.n_joints, log)

        for role in roles:
            graphs[role] = {"file": fp32_paths[role].name, **graph_io_spec(fp32_paths[role]),
                            "int8": int8 and role in shrunk, "fp16_weights": fp16 and role in shrunk}
        control_hz = next((float(e["control_hz"]) for e in envs if "control_hz" in e), load_sim_config().control_hz)
        content = {
            "variant": variant, "conditioning": CONDITIONING[variant], "opset": opset,
            "exporter": "dynamo" if dynamo else "torchscript",
            "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "checkpoint": {"file": checkpoint.name, "sha256": meta["hypergoal.checkpoint_sha256"],
                           "seed": ckpt.get("seed"), "progress": ckpt.get("progress")},
            "training": {"tasks": tasks,
                         "difficulties": sorted({e["difficulty"] for e in envs if "difficulty" in e}),
                         "demos": summary.get("demos"), "frames": summary.get("frames")},
            "graphs": graphs,
            "image": {"height_px": image_shape[0], "width_px": image_shape[1], "channels": 3, "dtype": "uint8",
                      "layout": "HWC RGB", "crop_px": None if cfg.data.crop_px is None else list(cfg.data.crop_px),
                      "size_px": cfg.data.image_size_px, "resize": "block mean rounded half up", "scale": "1/255"},
            "latent_dim": cfg.model.latent_dim,
            "proprio": {"dim": int(stats.proprio_mean.size), "names": [*arm.joint_names, "gripper"],
                        "mean": stats.proprio_mean.tolist(), "std": stats.proprio_std.tolist(),
                        "embed_dim": cfg.model.proprio_embed_dim},
            "action": {"dim": int(stats.action_mean.size), "chunk": cfg.data.chunk,
                       "names": [*arm.joint_names, "gripper"], "units": "joint targets [rad], gripper opening [0, 1]",
                       "mean": stats.action_mean.tolist(), "std": stats.action_std.tolist(),
                       "ensemble_decay": DEFAULT_ENSEMBLE_DECAY},
            "policy_input": ["latent_prev", "latent_current", "proprio_embed_prev", "proprio_embed"],
            "theta": policy.layout.to_dict() if policy.uses_theta else None,
            "goal": {"epsilon": eps, "metric": "euclidean", "hold_ticks": DEFAULT_GOAL_HOLD_TICKS,
                     "epsilon_source": eps_source,
                     "calibration": calibration,
                     "latent_distance_max": latent_distance_max(policy, reference["latent"])},
            "robot": _robot_section(arm),
            "control": {"rate_hz": control_hz},
            "parity": report,
            **({} if camera is None else {"camera": camera}),
        }
        try:
            write_manifest(staging, content, sign_key=sign_key)
        except BundleError as err:
            raise ExportError(f"no bundle was written: {err}") from None
        if out.exists():
            shutil.rmtree(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        os.replace(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    files = {p.name: p.stat().st_size for p in sorted(out.iterdir())}
    return ExportResult(out, variant, report, calibration, eps, files, time.monotonic() - start)
