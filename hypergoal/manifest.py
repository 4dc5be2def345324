"""The bundle manifest (DESIGN §4): what hypergoal-export writes and the runtime verifies before it moves anything.

A bundle is a folder of ONNX graphs plus ``manifest.yaml``. The manifest is plain YAML (readable by any language)
holding the format version, the graphs with their input/output names and shapes, image preprocessing,
proprioception/action normalisation, the theta layout of the target MLP, the goal threshold epsilon, the arm's
joint names and limits, the control rate and the sha256 of every file. Numpy + PyYAML only.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hypergoal.errors import HypergoalError
from hypergoal.theta import ThetaLayout

FORMAT = "hypergoal-bundle"
FORMAT_VERSION = 1
MANIFEST_NAME = "manifest.yaml"
#: weight exp(-decay * age) of older action-chunk predictions for the same tick (temporal ensembling, ACT-style)
DEFAULT_ENSEMBLE_DECAY = 0.1
#: the latent distance must stay below epsilon this many consecutive ticks before the goal counts as reached
DEFAULT_GOAL_HOLD_TICKS = 3

#: which graphs each variant ships; ``conditioning`` says when the target MLP's weights theta are computed
VARIANT_GRAPHS = {
    "full": ("encoder", "proprio", "hypernet"),
    "goal": ("encoder", "proprio", "hypernet_goal"),
    "hyperzero": ("encoder", "proprio", "hypernet_goal"),
    "gcbc": ("encoder", "proprio", "policy"),
}
CONDITIONING = {"full": "per_step", "goal": "per_goal", "hyperzero": "per_goal", "gcbc": "none"}


class BundleError(HypergoalError):
    """A bundle is missing, altered, of another format, or does not fit the arm (exit code 1)."""


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _require(raw: dict, key: str, where: str = "manifest") -> Any:
    if key not in raw:
        raise BundleError(f"the bundle's {where} lacks {key!r}; re-export the bundle with hypergoal-export.")
    return raw[key]


@dataclass(frozen=True)
class Manifest:
    """A parsed manifest. ``raw`` is the whole YAML document; the properties are the parts the runtime uses,
    as numpy float32 arrays where they are vectors."""

    raw: dict[str, Any]
    folder: Path

    @property
    def variant(self) -> str:
        return self.raw["variant"]

    @property
    def conditioning(self) -> str:
        return CONDITIONING[self.variant]

    def graph_path(self, role: str) -> Path:
        return self.folder / self.raw["graphs"][role]["file"]

    @property
    def theta_layout(self) -> ThetaLayout | None:
        theta = self.raw.get("theta")
        return None if theta is None else ThetaLayout(tuple(theta["dims"]))

    def vector(self, section: str, key: str) -> np.ndarray:
        return np.asarray(self.raw[section][key], dtype=np.float32)

    @property
    def latent_dim(self) -> int:
        return int(self.raw["latent_dim"])

    @property
    def chunk(self) -> int:
        return int(self.raw["action"]["chunk"])

    @property
    def action_dim(self) -> int:
        return int(self.raw["action"]["dim"])

    @property
    def image_shape(self) -> tuple[int, int, int]:
        image = self.raw["image"]
        return int(image["height_px"]), int(image["width_px"]), 3

    @property
    def epsilon(self) -> float:
        return float(self.raw["goal"]["epsilon"])

    @property
    def control_hz(self) -> float:
        return float(self.raw["control"]["rate_hz"])


def write_manifest(folder: Path, content: dict[str, Any]) -> Path:
    """Add format, version and the sha256 of every other file in ``folder``; write ``manifest.yaml``."""
    files = sorted(p.name for p in folder.iterdir() if p.is_file() and p.name != MANIFEST_NAME)
    doc = {"format": FORMAT, "format_version": FORMAT_VERSION, **content,
           "files": {name: sha256_file(folder / name) for name in files}}
    path = folder / MANIFEST_NAME
    path.write_text(yaml.safe_dump(doc, sort_keys=False, width=120))
    return path


def read_manifest(folder: Path | str, *, verify: bool = True) -> Manifest:
    """Parse ``folder/manifest.yaml``; with ``verify`` check format, version and every file's sha256.

    Raises :class:`BundleError` with one sentence naming what is wrong.
    """
    folder = Path(folder)
    path = folder / MANIFEST_NAME
    if not folder.is_dir():
        raise BundleError(f"no bundle folder at {folder}; give the folder hypergoal-export wrote.")
    if not path.is_file():
        raise BundleError(f"{folder} has no {MANIFEST_NAME}; give the folder hypergoal-export wrote.")
    try:
        raw = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise BundleError(f"{path} is not readable YAML ({type(err).__name__}); re-export the bundle.") from err
    if not isinstance(raw, dict) or raw.get("format") != FORMAT:
        raise BundleError(f"{path} is not a hypergoal bundle manifest; give the folder hypergoal-export wrote.")
    if raw.get("format_version") != FORMAT_VERSION:
        raise BundleError(f"{path} has bundle format version {raw.get('format_version')!r}, this runtime reads "
                          f"version {FORMAT_VERSION}; re-export the model with this hypergoal.")
    variant = _require(raw, "variant")
    if variant not in VARIANT_GRAPHS:
        raise BundleError(f"{path} names the unknown variant {variant!r}; variants are: "
                          f"{', '.join(VARIANT_GRAPHS)}.")
    graphs = _require(raw, "graphs")
    for role in VARIANT_GRAPHS[variant]:
        if role not in graphs:
            raise BundleError(f"{path} lists no {role} graph, which the {variant} variant needs; re-export it.")
    for key in ("image", "proprio", "action", "goal", "robot", "control", "latent_dim"):
        _require(raw, key)
    if verify:
        files = _require(raw, "files")
        for role in VARIANT_GRAPHS[variant]:
            name = graphs[role]["file"]
            if name not in files:
                raise BundleError(f"{path} has no sha256 for {name}; re-export the bundle.")
        for name, expected in files.items():
            file = folder / name
            if not file.is_file():
                raise BundleError(f"the bundle {folder} lacks {name}; copy the whole folder or re-export it.")
            if sha256_file(file) != expected:
                raise BundleError(f"{file} does not match the sha256 in the manifest (changed or corrupted); "
                                  f"copy the bundle again or re-export it.")
    return Manifest(raw, folder)
