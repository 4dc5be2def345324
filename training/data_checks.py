"""What ``hypergoal-train`` checks on every dataset before it trains, so that a file the arm or the export cannot
use is refused in the first seconds with one sentence instead of after the whole training budget.

Read are the files' metadata and their small per-frame arrays (actions, joints, gripper, privileged state), never
the images. Checked, for every demo: the keys and shapes :meth:`DemoStore.load` needs; the target arm's widths
(actions = its joint targets + 1 gripper command, joint positions = its joint count, the gripper one opening value
a frame); the camera images (T, H, W, 3) uint8, one size over all files, square after ``crop_px`` and a whole
multiple of ``image_size_px`` (what the exported encoder's block-mean resize needs); finite values and gripper
values within the opening range [0, 1]; the split masks (``mask/train``, ``mask/valid``) of each file.
docs/dataset.md describes the format.
"""

from __future__ import annotations

from collections.abc import Sequence
from contextlib import ExitStack
from pathlib import Path

import h5py
import numpy as np

from hypergoal.robot import RobotDescription
from hypergoal.training.data import DataConfig, DataError, _DemoSource, _scan_file, read_masks

#: gripper readings and commands are opening fractions in [0, 1]; this much outside still counts as sensor noise
GRIPPER_RANGE_TOLERANCE = 0.05


def check_datasets(paths: Sequence[str | Path], cfg: DataConfig, robot: RobotDescription) -> int:
    """Check every demo of every file for training ``robot``; raises :class:`DataError` (one sentence: what is
    wrong, where, what to do) at the first problem, returns the number of demos checked."""
    if not paths:
        raise DataError("no demo files were given; pass at least one with --data.")
    image_shapes: dict[tuple[int, int], str] = {}
    demos = 0
    with ExitStack() as stack:
        for path in (Path(p).resolve() for p in paths):
            sources = _scan_file(path, cfg, stack)
            read_masks(sources[0].group.file, path)
            for src in sources:
                _check_widths(src, cfg, robot)
                _check_image(src, cfg, image_shapes)
                _check_values(src, cfg, robot)
            demos += len(sources)
    return demos


def _check_widths(src: _DemoSource, cfg: DataConfig, robot: RobotDescription) -> None:
    """Actions (T, J+1), joint positions (T, J), gripper (T,) or (T, 1) for an arm of J joints."""
    joints = robot.n_joints
    actions = src.group["actions"]
    if actions.shape[1:] != (joints + 1,):
        raise DataError(f"the actions of demo {src.label} have shape {actions.shape} but the {robot.name} arm takes "
                        f"{joints + 1} values a frame ({joints} joint targets [rad] + 1 gripper command); record "
                        f"absolute joint targets and the gripper command as docs/dataset.md describes.")
    obs = src.group["obs"]
    position = obs[cfg.joint_key]
    if position.shape[1:] != (joints,):
        raise DataError(f"obs {cfg.joint_key!r} of demo {src.label} has shape {position.shape} but the {robot.name} "
                        f"arm has {joints} joints; set data.joint_key to the key holding its {joints} joint "
                        f"positions [rad].")
    gripper = obs[cfg.gripper_key]
    if gripper.shape[1:] not in ((), (1,)):
        raise DataError(f"obs {cfg.gripper_key!r} of demo {src.label} has shape {gripper.shape} but the gripper is "
                        f"one opening value a frame, (T, 1) in [0, 1] (1 = open); convert it (two finger positions "
                        f"[m]: the gap between the fingers / {robot.gripper_width_max_m} m) or set data.gripper_key "
                        f"to such a key.")


def _check_image(src: _DemoSource, cfg: DataConfig, seen: dict[tuple[int, int], str]) -> None:
    """One camera size over all demos, which the exported encoder can bring to ``image_size_px`` by block means."""
    height, width = src.group["obs"][cfg.image_key].shape[1:3]
    if seen and (height, width) not in seen:
        (other_h, other_w), other = next(iter(seen.items()))
        raise DataError(f"the images of demo {src.label} are {height}x{width} px but those of demo {other} are "
                        f"{other_h}x{other_w} px; the exported encoder takes one camera size, so train on files "
                        f"recorded with the same camera.")
    if (height, width) in seen:
        return
    seen[(height, width)] = src.label
    size = cfg.image_size_px
    side_h, side_w = (cfg.crop_px[2], cfg.crop_px[3]) if cfg.crop_px is not None else (height, width)
    if side_h == side_w and side_h % size == 0:
        return
    what = f"{height}x{width} px" + (f" ({side_h}x{side_w} after crop_px)" if cfg.crop_px is not None else "")
    if side_h == side_w:
        sizes = ", ".join(str(d) for d in range(side_h // 2, 7, -1) if side_h % d == 0) or str(side_h)
        fix = f"set data.image_size_px to a divisor of {side_h} ({sizes}) or data.crop_px to a square whose side " \
              f"is a multiple of {size}"
    else:
        fix = f"set data.crop_px to a square [top, left, side, side] whose side is a multiple of {size}"
    raise DataError(f"the images of demo {src.label} are {what}, which the exported encoder cannot bring to "
                    f"image_size_px {size} by whole block means (it needs a square whose side is a multiple of "
                    f"{size}); {fix}.")


def _check_values(src: _DemoSource, cfg: DataConfig, robot: RobotDescription) -> None:
    """Finite actions, joints, gripper and privileged state; gripper readings and commands in [0, 1]."""
    obs = src.group["obs"]
    arrays = {"actions": src.group["actions"], **{f"obs {k!r}": obs[k] for k in (cfg.joint_key, cfg.gripper_key)},
              **{f"obs {k!r}": obs[k] for k in cfg.privileged_keys if isinstance(obs.get(k), h5py.Dataset)}}
    values = {}
    for what, dataset in arrays.items():
        try:
            values[what] = np.asarray(dataset[()], dtype=np.float64).reshape(src.length, -1)
        except (OSError, ValueError, TypeError) as err:
            raise DataError(f"cannot read {what} of demo {src.label} ({err}); the file is damaged or the key "
                            f"holds no numbers, collect it again.") from err
        bad = np.flatnonzero(~np.isfinite(values[what]).all(axis=1))
        if bad.size:
            raise DataError(f"demo {src.label} has non-finite {what} (NaN or inf) at frame {bad[0]}; drop that demo "
                            f"or collect it again.")
    gripper = {f"obs {cfg.gripper_key!r}": values[f"obs {cfg.gripper_key!r}"][:, 0],
               "gripper command (the actions' last column)": values["actions"][:, -1]}
    for what, value in gripper.items():
        outside = np.flatnonzero((value < -GRIPPER_RANGE_TOLERANCE) | (value > 1 + GRIPPER_RANGE_TOLERANCE))
        if outside.size:
            raise DataError(f"the {what} of demo {src.label} is {value[outside[0]]:.4g} at frame {outside[0]}, "
                            f"outside the opening fractions [0, 1] (1 = open) the {robot.name} arm takes; rescale "
                            f"it as docs/dataset.md describes.")
