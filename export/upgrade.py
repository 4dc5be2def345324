"""Upgrade bundles without re-exporting: the graphs stay byte for byte.

    python -m hypergoal.export.upgrade BUNDLE [BUNDLE ...] [--sign KEY]
    python -m hypergoal.export.upgrade BUNDLE [BUNDLE ...] --camera-frames DEMOS.hdf5 [DEMOS.hdf5 ...]
                                       [--train-config YAML | --augment-brightness B --augment-contrast C
                                        --augment-pixel-noise-std S --augment-white-balance W
                                        --augment-blur-sigma-px SIGMA] [--sign KEY]

Version 1 kept the graphs' sha256 in the manifest's ``files`` section, which left the manifest itself uncovered.
This checks those digests, drops the section, validates the manifest against the version-2 schema and seals the
folder with ``SHA256SUMS`` over every file (signed with ``--sign``). A bundle that fails a check is left untouched.

``--camera-frames`` adds (or replaces) the manifest's ``camera`` section, the statistics hypergoal-run's camera
health monitor compares the live camera with (``hypergoal.frame_stats``), from demos the simulator rendered
(``hypergoal-collect``: HDF5 files of the bundle's task, e.g. two expert episodes at each of d0-d2), and reseals the
folder. The accepted range is widened by the photometric augmentation the model was trained with: the amounts in
``--train-config`` (the training config file it was trained with) or given one by one (0 when not given); the blur
sigma is the training's, at the encoder's input, and is scaled to the camera's resolution with the bundle's image
section (crop or frame side over ``size_px``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import h5py
import numpy as np
import yaml

from hypergoal.cli_util import run_cli
from hypergoal.digests import sha256_file
from hypergoal.errors import UsageError
from hypergoal.frame_stats import blur_sigma_at_camera, summarise
from hypergoal.manifest import (MANIFEST_NAME, BundleError, read_manifest, validate_manifest,
                                write_manifest)


def upgrade(folder: Path, sign_key: Path | None = None) -> bool:
    """Upgrade ``folder`` in place; False when it already is a version-2 bundle."""
    path = folder / MANIFEST_NAME
    raw = yaml.safe_load(path.read_text()) if path.is_file() else None
    if not isinstance(raw, dict):
        raise BundleError(f"{folder} has no readable {MANIFEST_NAME}; give a bundle folder.")
    if raw.get("format_version") != 1:
        read_manifest(folder)
        return False
    files = raw.pop("files", None) or {}
    for name, expected in files.items():
        if not (folder / name).is_file() or sha256_file(folder / name) != expected:
            raise BundleError(f"{folder / name} does not match the sha256 its version-1 manifest records; copy the "
                              f"bundle again before upgrading it.")
    content = {k: v for k, v in raw.items() if k not in ("format", "format_version")}
    validate_manifest({**raw, "format_version": 2}, str(path))
    write_manifest(folder, content, sign_key=sign_key)
    read_manifest(folder)
    return True


def read_camera_frames(files: list[Path], task: str, image_key: str = "agentview_image") -> tuple[list, str]:
    """Every demo's frames (T, H, W, 3) uint8 in the HDF5 demo ``files`` that show ``task``, and in words where they
    came from; a UsageError names a file that is not a demo file or holds another task."""
    episodes, parts = [], []
    for file in files:
        try:
            with h5py.File(file, "r") as f:
                env = json.loads(f["data"].attrs["env_args"]).get("env_kwargs", {})
                if env.get("task") != task:
                    raise UsageError(f"{file} holds demos of {env.get('task')!r}, not of the bundle's task {task!r}; "
                                     f"collect frames of {task} with hypergoal-collect --task {task}.")
                names = sorted(f["data"], key=lambda n: int(n.rsplit("_", 1)[-1]) if n[-1].isdigit() else 0)
                for name in names:
                    episodes.append(np.asarray(f["data"][name]["obs"][image_key][()], np.uint8))
                parts.append(f"{len(names)} {env.get('difficulty', '?')}")
        except (OSError, KeyError, ValueError, TypeError) as err:
            if isinstance(err, UsageError):
                raise
            raise UsageError(f"{file} is not a readable demo file with {image_key} frames ({type(err).__name__}); "
                             f"give HDF5 files written by hypergoal-collect.") from None
    if not episodes:
        raise UsageError("--camera-frames gave no demos; give HDF5 files written by hypergoal-collect.")
    return episodes, f"{len(episodes)} expert demos rendered by the simulator ({task}: {', '.join(parts)})"


def add_camera_stats(folder: Path, frame_files: list[Path], *, brightness: float = 0.0, contrast: float = 0.0,
                     pixel_noise_std: float = 0.0, white_balance: float = 0.0, blur_sigma_px: float = 0.0,
                     sign_key: Path | None = None) -> dict:
    """Write the ``camera`` section of the (verified, version-2) bundle in ``folder`` from the demos in
    ``frame_files`` and the training augmentation's amounts (``blur_sigma_px`` at the encoder's input); reseals the
    folder. Returns the section."""
    manifest = read_manifest(folder)
    tasks = manifest.doc.training.tasks
    if len(tasks) != 1:
        raise UsageError(f"{folder} was trained on {len(tasks)} tasks ({', '.join(tasks) or 'none recorded'}); the "
                         f"camera statistics are added for a bundle of one task.")
    episodes, source = read_camera_frames(frame_files, tasks[0])
    shape = episodes[0].shape[1:]
    if shape != manifest.image_shape:
        raise UsageError(f"the frames in --camera-frames are {shape[0]}x{shape[1]} but {folder} takes "
                         f"{manifest.image_shape[0]}x{manifest.image_shape[1]} frames; collect them with the "
                         f"camera the bundle was trained on.")
    image = manifest.doc.image
    camera_side_px = image.crop_px[2] if image.crop_px is not None else image.height_px
    section = summarise(episodes, source=source, brightness=brightness, contrast=contrast,
                        pixel_noise_std=pixel_noise_std, white_balance=white_balance,
                        blur_sigma_camera_px=blur_sigma_at_camera(blur_sigma_px, camera_side_px, image.size_px))
    content = {k: v for k, v in manifest.raw.items() if k not in ("format", "format_version")}
    content["camera"] = section
    write_manifest(folder, content, sign_key=sign_key)
    read_manifest(folder)
    return section


def augmentation_of(train_config: Path | None, args) -> dict[str, float]:
    """The photometric augmentation amounts, as :func:`add_camera_stats` takes them: from a training config file,
    else the options (0 when not given)."""
    if train_config is None:
        return {"brightness": args.augment_brightness, "contrast": args.augment_contrast,
                "pixel_noise_std": args.augment_pixel_noise_std, "white_balance": args.augment_white_balance,
                "blur_sigma_px": args.augment_blur_sigma_px}
    from hypergoal.training.config import load_train_config  # resolves the extends chain

    raw = yaml.safe_load(Path(train_config).read_text()) if Path(train_config).is_file() else None
    if not isinstance(raw, dict):
        raise UsageError(f"--train-config {train_config} is not a readable training config; give the YAML the "
                         f"model was trained with (config/train/).")
    cfg = load_train_config(train_config)
    return {"brightness": float(cfg.augment_brightness), "contrast": float(cfg.augment_contrast),
            "pixel_noise_std": float(cfg.augment_pixel_noise_std), "white_balance": float(cfg.augment_white_balance),
            "blur_sigma_px": float(cfg.augment_blur_sigma_px)}


def _main(argv: list[str] | None) -> int:
    p = argparse.ArgumentParser(prog="python -m hypergoal.export.upgrade", description=__doc__.splitlines()[0])
    p.add_argument("bundles", nargs="+", type=Path, help="bundle folders to upgrade in place")
    p.add_argument("--sign", type=Path, default=None, help="Ed25519 private key (PEM) to sign the digest list with")
    p.add_argument("--camera-frames", nargs="+", type=Path, default=None, metavar="DEMOS.hdf5",
                   help="add the camera statistics from these demo files of the bundle's task (hypergoal-collect)")
    p.add_argument("--train-config", type=Path, default=None,
                   help="with --camera-frames: the training config the bundle was trained with (its augment_* "
                        "amounts widen the accepted range)")
    p.add_argument("--augment-brightness", type=float, default=0.0, help="without --train-config: image gain 1 +- B")
    p.add_argument("--augment-contrast", type=float, default=0.0, help="without --train-config: contrast 1 +- C")
    p.add_argument("--augment-pixel-noise-std", type=float, default=0.0,
                   help="without --train-config: Gaussian pixel noise [0-255 units]")
    p.add_argument("--augment-white-balance", type=float, default=0.0,
                   help="without --train-config: red gain 1 + w, blue gain 1 - w, w in +- W")
    p.add_argument("--augment-blur-sigma-px", type=float, default=0.0,
                   help="without --train-config: largest Gaussian blur sigma at the encoder's input [px]")
    args = p.parse_args(argv)
    aug = augmentation_of(args.train_config, args) if args.camera_frames else None
    for folder in args.bundles:
        print(f"{folder}: {'upgraded to version 2' if upgrade(folder, args.sign) else 'already version 2'}")
        if aug is not None:
            section = add_camera_stats(folder, args.camera_frames, sign_key=args.sign, **aug)
            print(f"{folder}: camera statistics of {section['frames']} frames ({section['source']}) added")
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_cli(_main, argv)


if __name__ == "__main__":
    sys.exit(main())
