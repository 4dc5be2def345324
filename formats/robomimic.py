"""The project's demo files (robomimic layout, DESIGN §4) read and written one demo at a time.

Layout: ``data/demo_K/obs/<key>`` per frame, ``data/demo_K/<array>`` (``actions``, ``rewards``, ``dones``,
``imitate``), attrs on each demo and on ``data`` (``env_args`` as JSON), ``mask/train`` and ``mask/valid``. A file
is written under a temporary name and renamed into place on :meth:`RobomimicWriter.close`.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from hypergoal.formats.keys import FormatError
from hypergoal.partial_file import open_partial

IMAGE_GZIP_LEVEL = 4
_DEMO_NAME = re.compile(r"demo_(\d+)")
_RESERVED_DATA_ATTRS = ("env_args", "total")


@dataclass
class Demo:
    """One episode in robomimic names (T frames): ``obs`` per-frame obs by key, ``arrays`` the per-frame arrays
    beside ``obs`` (``actions`` (T, A), ``rewards``, ...), ``attrs`` the demo's scalar attributes, ``task`` the
    task it shows."""

    obs: dict[str, np.ndarray]
    arrays: dict[str, np.ndarray]
    attrs: dict[str, Any] = field(default_factory=dict)
    task: str = ""

    @property
    def num_frames(self) -> int:
        return len(self.arrays["actions"])


def plain(value: Any) -> Any:
    """An HDF5 attribute as a JSON-able Python value."""
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray):
        return [plain(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    return value


class RobomimicReader:
    """Open demo file ``path``; demos are read one at a time by :meth:`demo`, in :attr:`names` order (by K)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        if not self.path.is_file():
            raise FormatError(f"demo file {self.path} does not exist or is not a file; check the path.")
        try:
            self.file = h5py.File(self.path, "r")
        except OSError as err:
            raise FormatError(f"{self.path} is not a readable HDF5 file ({err}); pass a demo file in the robomimic "
                              f"layout.") from err
        data = self.file.get("data")
        if not isinstance(data, h5py.Group):
            self.file.close()
            raise FormatError(f"{self.path} has no 'data' group; pass a demo file in the robomimic layout.")
        self.data = data
        self.names = sorted((n for n in data if _DEMO_NAME.fullmatch(n)), key=lambda n: int(n.split("_")[1]))
        if not self.names:
            self.file.close()
            raise FormatError(f"{self.path} holds no demo_K groups; collect demos into it first.")
        self.env_args = plain(data.attrs.get("env_args", "{}"))
        self.data_attrs = {k: plain(v) for k, v in data.attrs.items() if k not in _RESERVED_DATA_ATTRS}
        mask = self.file.get("mask")
        self.valid_names = [plain(n) for n in mask["valid"][()]] if mask is not None and "valid" in mask else []

    def demo(self, name: str) -> Demo:
        group = self.data[name]
        try:
            obs = {key: ds[()] for key, ds in group.get("obs", {}).items() if isinstance(ds, h5py.Dataset)}
            arrays = {key: ds[()] for key, ds in group.items() if isinstance(ds, h5py.Dataset)}
        except OSError as err:
            raise FormatError(f"cannot read {self.path}:{name} ({err}); the file is damaged, collect it "
                              f"again.") from err
        if "actions" not in arrays:
            raise FormatError(f"{self.path}:{name} has no 'actions' array; pass a demo file in the robomimic "
                              f"layout.")
        attrs = {k: plain(v) for k, v in group.attrs.items()}
        return Demo(obs=obs, arrays=arrays, attrs=attrs, task=str(attrs.get("task", "")))

    def close(self) -> None:
        self.file.close()

    def __enter__(self) -> RobomimicReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class RobomimicWriter:
    """Appends :class:`Demo` s as ``demo_0``, ``demo_1``, ... to a new file at ``path`` (an existing one only with
    ``force``)."""

    def __init__(self, path: Path, env_args: str, *, force: bool = False):
        self.path = Path(path)
        self.tmp_path, self.file = open_partial(self.path, lambda p: h5py.File(p, "w"), force=force, option="OUT",
                                                error=FormatError)
        self.data = self.file.create_group("data")
        self.data.attrs["env_args"] = env_args
        self.names: list[str] = []
        self.total = 0

    def add(self, demo: Demo) -> str:
        name = f"demo_{len(self.names)}"
        group = self.data.create_group(name)
        group.attrs.update({k: v for k, v in demo.attrs.items() if v is not None})
        group.attrs["num_samples"] = demo.num_frames
        for key, value in demo.arrays.items():
            group.create_dataset(key, data=value)
        obs = group.create_group("obs")
        for key, value in demo.obs.items():
            if value.dtype == np.uint8 and value.ndim == 4:
                obs.create_dataset(key, data=value, chunks=(1, *value.shape[1:]), compression="gzip",
                                   compression_opts=IMAGE_GZIP_LEVEL)
            else:
                obs.create_dataset(key, data=value)
        self.names.append(name)
        self.total += demo.num_frames
        return name

    def close(self, valid_names: list[str], data_attrs: dict[str, Any]) -> Path:
        """Write the masks (``valid_names`` held out, the rest train), the total and ``data_attrs``, then move the
        file into place."""
        valid = set(valid_names)
        mask = self.file.create_group("mask")
        mask.create_dataset("train", data=np.array([n for n in self.names if n not in valid], dtype="S"))
        mask.create_dataset("valid", data=np.array([n for n in self.names if n in valid], dtype="S"))
        self.data.attrs["total"] = self.total
        for key, value in data_attrs.items():
            self.data.attrs[key] = (json.dumps(value) if isinstance(value, dict)
                                    else np.asarray(value) if isinstance(value, list) else value)
        self.file.close()
        os.replace(self.tmp_path, self.path)
        return self.path

    def abort(self) -> None:
        """Drop the partial file: nothing is left behind."""
        try:
            self.file.close()
        finally:
            self.tmp_path.unlink(missing_ok=True)
