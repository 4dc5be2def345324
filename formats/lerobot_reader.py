"""Reads a LeRobot v3.x dataset folder one episode at a time, with pyarrow and PyAV (no torch, no hub).

Episodes come in the order of ``meta/episodes``; an episode's rows are read from the row groups of its data file
that can hold them, its camera frames by time range from its video file (LeRobot packs many episodes into one
MP4), or decoded from the PNG/JPEG bytes of an ``image`` feature.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from hypergoal.formats.cache import is_lerobot_folder
from hypergoal.formats.keys import FormatError
from hypergoal.formats.video import decode_segment

SUPPORTED_MAJOR = "v3"
CAMERA_DTYPES = ("video", "image")


@dataclass(frozen=True)
class EpisodeMeta:
    """One row of ``meta/episodes``: index, length (frames), tasks, and where its rows and videos are."""

    index: int
    length: int
    tasks: tuple[str, ...]
    row: dict[str, Any]


class LeRobotReader:
    """Open the dataset folder ``root``: :attr:`info`, :attr:`fps`, :attr:`features`, :attr:`cameras`; episodes
    through :meth:`episodes`, their columns through :meth:`frames` and their camera frames through
    :meth:`camera`."""

    def __init__(self, root: Path):
        self.root = Path(root)
        if not is_lerobot_folder(self.root):
            raise FormatError(f"{self.root} is not a LeRobot dataset folder (no meta/info.json); pass the folder "
                              f"that holds meta/, data/ and videos/.")
        try:
            self.info = json.loads((self.root / "meta" / "info.json").read_text())
        except (OSError, ValueError) as err:
            raise FormatError(f"cannot read {self.root}/meta/info.json ({err}); fetch the dataset again.") from err
        version = str(self.info.get("codebase_version", ""))
        if not version.startswith(SUPPORTED_MAJOR):
            raise FormatError(f"{self.root} is a LeRobot {version or 'unversioned'} dataset; only {SUPPORTED_MAJOR}.x "
                              f"is read here, so convert it with LeRobot's own v3.0 converter first.")
        for key in ("fps", "features", "data_path", "total_episodes"):
            if key not in self.info:
                raise FormatError(f"{self.root}/meta/info.json has no {key!r}; the dataset is incomplete, fetch it "
                                  f"again.")
        self.fps = float(self.info["fps"])
        self.features: dict[str, dict[str, Any]] = self.info["features"]
        self.cameras = [k for k, f in self.features.items() if f.get("dtype") in CAMERA_DTYPES]
        self._episode_files = sorted((self.root / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
        if not self._episode_files:
            raise FormatError(f"{self.root} has no meta/episodes/chunk-*/file-*.parquet; the dataset is incomplete, "
                              f"fetch it again.")
        self._open_path: Path | None = None
        self._open_file: pq.ParquetFile | None = None
        self._row_group_ranges: list[tuple[int, int]] = []

    @property
    def extra(self) -> dict[str, Any]:
        """What this project stored under ``hypergoal`` in info.json (empty for other datasets)."""
        return self.info.get("hypergoal") or {}

    def episodes(self) -> Iterator[EpisodeMeta]:
        """Every episode's metadata, in order, read in batches (never the whole table)."""
        for path in self._episode_files:
            for batch in pq.ParquetFile(path).iter_batches(batch_size=256):
                for row in batch.to_pylist():
                    row = {k: v for k, v in row.items() if not k.startswith("stats/")}
                    yield EpisodeMeta(index=int(row["episode_index"]), length=int(row["length"]),
                                      tasks=tuple(row.get("tasks") or ()), row=row)

    # -- tabular columns ---------------------------------------------------------------------------------------
    def _data_file(self, meta: EpisodeMeta) -> pq.ParquetFile:
        path = self.root / self.info["data_path"].format(chunk_index=meta.row["data/chunk_index"],
                                                         file_index=meta.row["data/file_index"])
        if path != self._open_path:
            if not path.is_file():
                raise FormatError(f"episode {meta.index}'s data file {path} is missing; fetch the dataset again.")
            self._open_file, self._open_path = pq.ParquetFile(path), path
            self._row_group_ranges = [self._episode_range(i) for i in range(self._open_file.num_row_groups)]
        return self._open_file

    def _episode_range(self, row_group: int) -> tuple[int, int]:
        """(min, max) episode_index of one row group of the open file, from its statistics when it has them."""
        meta = self._open_file.metadata.row_group(row_group)
        names = [meta.column(i).path_in_schema for i in range(meta.num_columns)]
        stats = meta.column(names.index("episode_index")).statistics if "episode_index" in names else None
        if stats is not None and stats.has_min_max:
            return int(stats.min), int(stats.max)
        values = self._open_file.read_row_group(row_group, columns=["episode_index"]).column(0)
        return int(pc.min(values).as_py()), int(pc.max(values).as_py())

    def frames(self, meta: EpisodeMeta, names: list[str]) -> dict[str, np.ndarray]:
        """The ``names`` columns of the episode's rows, in frame order: (T,) for a scalar, (T, n) for a vector,
        raw bytes (T,) object for an image feature."""
        file = self._data_file(meta)
        groups = [i for i, (low, high) in enumerate(self._row_group_ranges) if low <= meta.index <= high]
        table = file.read_row_groups(groups, columns=[*names, "episode_index", "frame_index"])
        table = table.filter(pc.equal(table["episode_index"], meta.index))
        table = table.sort_by("frame_index")
        if table.num_rows != meta.length:
            raise FormatError(f"episode {meta.index} has {table.num_rows} rows in {self._open_path} but its metadata "
                              f"says {meta.length}; the dataset is damaged, fetch it again.")
        return {name: _to_numpy(table[name], name) for name in names}

    # -- cameras -----------------------------------------------------------------------------------------------
    def camera(self, meta: EpisodeMeta, key: str) -> np.ndarray:
        """The episode's frames (T, H, W, 3) uint8 RGB of camera ``key``."""
        if self.features[key]["dtype"] == "image":
            encoded = self.frames(meta, [key])[key]
            return np.stack([_decode_image(item, key, meta.index) for item in encoded])
        chunk, file = meta.row[f"videos/{key}/chunk_index"], meta.row[f"videos/{key}/file_index"]
        path = self.root / self.info["video_path"].format(video_key=key, chunk_index=chunk, file_index=file)
        if not path.is_file():
            raise FormatError(f"episode {meta.index}'s video {path} is missing; fetch the dataset again.")
        return decode_segment(path, float(meta.row[f"videos/{key}/from_timestamp"]), meta.length, self.fps)

    def tasks(self) -> dict[int, str]:
        """task_index -> task text, from meta/tasks.parquet (pandas writes the text as the frame's index)."""
        table = pq.read_table(self.root / "meta" / "tasks.parquet")
        text = [field.name for field in table.schema if field.name != "task_index"
                and (pa.types.is_string(field.type) or pa.types.is_large_string(field.type))]
        if "task_index" not in table.column_names or not text:
            raise FormatError(f"{self.root}/meta/tasks.parquet has no task_index and task text columns; fetch the "
                              f"dataset again.")
        return dict(zip(table["task_index"].to_pylist(), table[text[0]].to_pylist()))


def _to_numpy(values: pa.ChunkedArray, name: str) -> np.ndarray:
    kind = values.type
    if pa.types.is_struct(kind):  # an image feature: {bytes, path}
        return np.array([item["bytes"] for item in values.to_pylist()], dtype=object)
    if pa.types.is_fixed_size_list(kind) or pa.types.is_list(kind) or pa.types.is_large_list(kind):
        flat = values.combine_chunks().flatten().to_numpy(zero_copy_only=False)
        return flat.reshape(len(values), -1)
    if pa.types.is_primitive(kind):
        return values.to_numpy(zero_copy_only=False)
    raise FormatError(f"column {name!r} has type {kind}, which is not a number, a vector of numbers or an image; map "
                      f"only such features.")


def _decode_image(data: bytes | None, key: str, episode: int) -> np.ndarray:
    image = None if data is None else cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise FormatError(f"an image of {key!r} in episode {episode} cannot be decoded; fetch the dataset again.")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
