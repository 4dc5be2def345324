"""A LeRobot folder given to ``hypergoal-train --data`` becomes a cached demo file, converted once.

The trainer reads robomimic HDF5 only. A LeRobot folder is converted (one episode at a time, with the default key
mapping) into ``<cache>/lerobot/<folder name>-<digest>.hdf5`` and that file is trained on; the digest covers the
folder's path, the size and time of every file in it, the mapping and :data:`CACHE_FORMAT`, so a changed dataset is
converted again and an unchanged one never. ``<cache>`` is ``$HYPERGOAL_CACHE_DIR``, else
``$XDG_CACHE_HOME/hypergoal``, else ``~/.cache/hypergoal``. This module imports neither pyarrow nor PyAV until a
folder has to be converted.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from hypergoal.formats.keys import FormatError, KeyMap

CACHE_FORMAT = 1  # bump when the converter's output for the same input changes


def is_lerobot_folder(path: Path) -> bool:
    """Whether ``path`` is a folder with a LeRobot ``meta/info.json``."""
    return Path(path).is_dir() and (Path(path) / "meta" / "info.json").is_file()


def cache_dir() -> Path:
    if os.environ.get("HYPERGOAL_CACHE_DIR"):
        return Path(os.environ["HYPERGOAL_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "hypergoal"


def _digest(folder: Path, keys: KeyMap) -> str:
    files = sorted(p for p in folder.rglob("*") if p.is_file())
    listing = [(str(p.relative_to(folder)), p.stat().st_size, p.stat().st_mtime_ns) for p in files]
    text = json.dumps({"folder": str(folder), "keys": keys.to_dict(), "format": CACHE_FORMAT, "files": listing})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def demo_file(path: Path, keys: KeyMap | None = None) -> Path:
    """``path`` itself for a demo file; for a LeRobot folder, its cached robomimic conversion (made if needed)."""
    path = Path(path)
    if not is_lerobot_folder(path):
        return path
    folder, keys = path.resolve(), keys or KeyMap()
    cached = cache_dir() / "lerobot" / f"{folder.name}-{_digest(folder, keys)}.hdf5"
    if cached.is_file():
        return cached
    try:
        from hypergoal.formats.convert import to_robomimic
    except ModuleNotFoundError as err:
        raise FormatError(f"reading the LeRobot folder {path} needs the [formats] extra (no module {err.name!r}); "
                          f"install it with pip install 'hypergoal[formats]'.") from err
    own = cached.with_name(f"{cached.stem}.{os.getpid()}.hdf5")  # several processes (torchrun) may convert at once
    to_robomimic(folder, own, keys, force=True)
    os.replace(own, cached)
    return cached
