"""Deliberate manifest edits for tests: change the manifest, then seal the bundle again (a new digest list), as
someone holding the bundle could; only a signature (hypergoal-run --trust) tells such an edit apart."""

from collections.abc import Callable
from pathlib import Path

import yaml

from hypergoal.digests import seal


def edit_manifest(folder: Path, change: Callable[[dict], dict | None]) -> dict:
    """Apply ``change`` to the parsed manifest (in place, or return a new mapping), write it, reseal the folder."""
    path = Path(folder) / "manifest.yaml"
    manifest = yaml.safe_load(path.read_text())
    manifest = change(manifest) or manifest
    path.write_text(yaml.safe_dump(manifest, sort_keys=False))
    seal(Path(folder))
    return manifest


def force_epsilon(folder: Path, epsilon: float, **goal) -> dict:
    """A bundle whose goal threshold is ``epsilon`` (and ``goal`` keys such as hold_ticks), consistent with its
    bound: the calibration is dropped and the recorded largest latent distance set above epsilon."""
    def change(manifest: dict) -> None:
        manifest["goal"].update(epsilon=epsilon, calibration=None, latent_distance_max=2 * epsilon, **goal)
    return edit_manifest(folder, change)
