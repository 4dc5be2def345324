"""Writes a LeRobot v3.0 dataset folder one episode at a time (memory: one episode, whatever their number).

Layout written (docs/lerobot.md): ``meta/info.json``, ``meta/stats.json``, ``meta/tasks.parquet``,
``meta/episodes/chunk-000/file-000.parquet``, ``data/chunk-CCC/file-FFF.parquet`` (episodes appended until a file
passes ``DATA_FILE_MB``) and one MP4 per episode and camera under ``videos/<camera>/chunk-CCC/file-FFF.mp4``.
The folder is built under a temporary name and renamed into place by :meth:`LeRobotWriter.close`.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from hypergoal.formats.keys import FormatError, KeyMap
from hypergoal.formats.robomimic import Demo
from hypergoal.formats.video import VideoSettings, encode_video, probe_video

CODEBASE_VERSION = "v3.0"
CHUNKS_SIZE = 1000  # files per chunk-CCC folder
DATA_FILE_MB = 100  # a data file takes further episodes until it reaches this size
VIDEO_FILE_MB = 200  # LeRobot's own limit, recorded in info.json (a video file here holds one episode)
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
EPISODE_ROWS_PER_WRITE = 256
#: LeRobot's bookkeeping columns of every frame
INDEX_FEATURES = {"timestamp": "float32", "frame_index": "int64", "episode_index": "int64", "index": "int64",
                  "task_index": "int64"}
ATTRS_COLUMN = "hypergoal.attrs"  # an episode's robomimic attrs, as JSON
_DTYPES = {np.dtype(np.float32): "float32", np.dtype(np.float64): "float64", np.dtype(np.int64): "int64",
           np.dtype(np.int32): "int32", np.dtype(np.uint8): "uint8", np.dtype(np.bool_): "bool"}


def chunk_and_file(counter: int) -> tuple[int, int]:
    return counter // CHUNKS_SIZE, counter % CHUNKS_SIZE


def column(values: np.ndarray) -> pa.Array:
    """(T,) -> a scalar column, (T, n) -> a fixed-size list column of width n."""
    if values.ndim == 1:
        return pa.array(values)
    return pa.FixedSizeListArray.from_arrays(pa.array(np.ascontiguousarray(values).reshape(-1)), values.shape[1])


class _RunningStats:
    """min, max, mean, std, count of one feature over every frame added, per dimension (float64 sums)."""

    def __init__(self) -> None:
        self.count, self.sum, self.sumsq, self.min, self.max = 0, None, None, None, None

    def add(self, values: np.ndarray) -> None:
        values = values.astype(np.float64)
        batch = (values.sum(0), np.square(values).sum(0), values.min(0), values.max(0))
        if self.sum is None:
            self.sum, self.sumsq, self.min, self.max = batch
        else:
            self.sum, self.sumsq = self.sum + batch[0], self.sumsq + batch[1]
            self.min, self.max = np.minimum(self.min, batch[2]), np.maximum(self.max, batch[3])
        self.count += len(values)

    def to_dict(self, image: bool = False) -> dict[str, Any]:
        mean = self.sum / self.count
        std = np.sqrt(np.maximum(self.sumsq / self.count - np.square(mean), 0.0))
        stats = {"min": self.min, "max": self.max, "mean": mean, "std": std}
        if image:  # LeRobot keeps image statistics per channel, shaped (3, 1, 1), of pixels scaled to [0, 1]
            stats = {k: (v / 255.0).reshape(3, 1, 1) for k, v in stats.items()}
        return {**{k: np.atleast_1d(v).tolist() for k, v in stats.items()}, "count": [self.count]}


class LeRobotWriter:
    """Appends :class:`Demo` s as episodes 0, 1, ... of a new dataset folder ``root`` recorded at ``fps`` [Hz].

    The features are fixed by the first demo: every later demo must carry the same keys, widths and dtypes.
    """

    def __init__(self, root: Path, fps: int, keys: KeyMap, video: VideoSettings, *, force: bool = False,
                 robot_type: str | None = None):
        self.root, self.fps, self.keys, self.video, self.robot_type = Path(root), fps, keys, video, robot_type
        if self.root.exists() and not (force and self.root.is_dir()):
            raise FormatError(f"{self.root} already exists; pass --force to overwrite it or choose another "
                              f"folder." if self.root.is_dir() else f"{self.root} is a file; name a folder for "
                              f"the LeRobot dataset.")
        self.tmp = self.root.with_name(f".{self.root.name}.partial")
        shutil.rmtree(self.tmp, ignore_errors=True)
        try:
            (self.tmp / "meta").mkdir(parents=True)
        except OSError as err:
            raise FormatError(f"cannot write {self.root} ({err.strerror or err}); choose a writable folder.") \
                from err
        self.features: dict[str, dict[str, Any]] | None = None
        self.stats: dict[str, _RunningStats] = {}
        self.tasks: dict[str, int] = {}
        self.num_episodes = self.num_frames = 0
        self.data_writer: pq.ParquetWriter | None = None
        self.data_file = -1  # counter of data files opened
        self.episode_rows: list[dict[str, Any]] = []
        self.episode_writer: pq.ParquetWriter | None = None

    # -- features ----------------------------------------------------------------------------------------------
    def _frame_columns(self, demo: Demo) -> dict[str, np.ndarray]:
        """LeRobot feature name -> per-frame values (T,) or (T, n) of ``demo``, in the mapping's names."""
        keys, label = self.keys, f"demo {self.num_episodes}"
        missing = [k for k, _ in keys.state_parts if k not in demo.obs] + [k for k in keys.images if k not in demo.obs]
        if missing:
            raise FormatError(f"{label} has no obs key(s) {', '.join(missing)} (it has: {', '.join(sorted(demo.obs))}"
                              f"); set images and state_parts in the key mapping to the keys the file uses.")
        frames = demo.num_frames
        state = [demo.obs[k].reshape(frames, -1) for k, _ in keys.state_parts]
        widths = [s.shape[1] for s in state]
        if widths != [w for _, w in keys.state_parts]:
            raise FormatError(f"{label}: the state parts {dict(keys.state_parts)} have widths {widths} in the file; "
                              f"set state_parts in the key mapping to the widths the file has.")
        columns = {keys.state_key: np.concatenate(state, axis=1).astype(np.result_type(*state)),
                   keys.action_key: demo.arrays["actions"].reshape(frames, -1)}
        for source, name in keys.obs_keys.items():
            if source in demo.obs:
                columns[name] = demo.obs[source].reshape(frames, -1)
        for source, name in keys.frame_keys.items():
            if source in demo.arrays:
                columns[name] = demo.arrays[source].reshape(frames, -1)
        for name, values in columns.items():
            if len(values) != frames or values.dtype not in _DTYPES:
                raise FormatError(f"{label}: {name} has shape {values.shape} and dtype {values.dtype} for "
                                  f"{frames} actions; the file is inconsistent, collect it again.")
            if values.shape[1] == 1:  # LeRobot stores a feature of shape (1,) as a scalar column
                columns[name] = values[:, 0]
        return columns

    def _describe(self, demo: Demo, columns: dict[str, np.ndarray]) -> dict[str, dict[str, Any]]:
        features: dict[str, dict[str, Any]] = {}
        for source, name in self.keys.images.items():
            image = demo.obs[source]
            if image.ndim != 4 or image.shape[3] != 3 or image.dtype != np.uint8:
                raise FormatError(f"obs {source!r} is {image.dtype} {image.shape}, not (T, H, W, 3) uint8; map "
                                  f"only RGB camera keys in images.")
            features[name] = {"dtype": "video", "shape": list(image.shape[1:]),
                              "names": ["height", "width", "channels"]}
        for name, values in columns.items():
            names = None
            if name == self.keys.state_key:
                names = [f"{k}.{i}" if width > 1 else k for k, width in self.keys.state_parts for i in range(width)]
            features[name] = {"dtype": _DTYPES[values.dtype], "shape": [1 if values.ndim == 1 else values.shape[1]],
                              "names": names}
        for name, dtype in INDEX_FEATURES.items():
            features[name] = {"dtype": dtype, "shape": [1], "names": None}
        return features

    # -- episodes ----------------------------------------------------------------------------------------------
    def add(self, demo: Demo) -> int:
        """Store one demo as the next episode; returns its episode index."""
        columns = self._frame_columns(demo)
        features = self._describe(demo, columns)
        if self.features is None:
            self.features = features
        elif features != self.features:
            changed = sorted(k for k in set(features) | set(self.features) if features.get(k) != self.features.get(k))
            raise FormatError(f"demo {self.num_episodes} differs from the first in {', '.join(changed)}; convert "
                              f"demos of one kind into one dataset.")
        episode, frames = self.num_episodes, demo.num_frames
        task_index = self.tasks.setdefault(demo.task, len(self.tasks))
        row: dict[str, Any] = {"episode_index": episode, "tasks": [demo.task], "length": frames}
        row.update(self._write_data(columns, episode, frames, task_index))
        chunk, file = chunk_and_file(episode)
        for source, name in self.keys.images.items():
            frames_rgb = demo.obs[source]
            encode_video(self.tmp / VIDEO_PATH.format(video_key=name, chunk_index=chunk, file_index=file),
                         frames_rgb, self.fps, self.video)
            self.stats.setdefault(name, _RunningStats()).add(frames_rgb.reshape(-1, 3))
            row.update({f"videos/{name}/chunk_index": chunk, f"videos/{name}/file_index": file,
                        f"videos/{name}/from_timestamp": 0.0, f"videos/{name}/to_timestamp": frames / self.fps})
        row.update({"meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0,
                    ATTRS_COLUMN: json.dumps(demo.attrs, sort_keys=True)})
        self.episode_rows.append(row)
        if len(self.episode_rows) >= EPISODE_ROWS_PER_WRITE:
            self._flush_episodes()
        self.num_episodes += 1
        self.num_frames += frames
        return episode

    def _write_data(self, columns: dict[str, np.ndarray], episode: int, frames: int,
                    task_index: int) -> dict[str, Any]:
        """Append the episode's rows to the current data file (a new one past DATA_FILE_MB)."""
        steps = np.arange(frames, dtype=np.int64)
        index_columns = {"timestamp": (steps / self.fps).astype(np.float32), "frame_index": steps,
                         "episode_index": np.full(frames, episode, dtype=np.int64),
                         "index": self.num_frames + steps, "task_index": np.full(frames, task_index, dtype=np.int64)}
        for name, values in {**columns, **index_columns}.items():
            self.stats.setdefault(name, _RunningStats()).add(values.reshape(frames, -1))
        table = pa.table({name: column(values) for name, values in {**columns, **index_columns}.items()})
        if self.data_writer is not None and self._data_path().stat().st_size >= DATA_FILE_MB * 2**20:
            self.data_writer.close()
            self.data_writer = None
        if self.data_writer is None:
            self.data_file += 1
            self._data_path().parent.mkdir(parents=True, exist_ok=True)
            self.data_writer = pq.ParquetWriter(self._data_path(), table.schema)
        self.data_writer.write_table(table)
        chunk, file = chunk_and_file(self.data_file)
        return {"data/chunk_index": chunk, "data/file_index": file, "dataset_from_index": self.num_frames,
                "dataset_to_index": self.num_frames + frames}

    def _data_path(self) -> Path:
        chunk, file = chunk_and_file(self.data_file)
        return self.tmp / DATA_PATH.format(chunk_index=chunk, file_index=file)

    def _flush_episodes(self) -> None:
        if not self.episode_rows:
            return
        table = pa.Table.from_pylist(self.episode_rows)
        if self.episode_writer is None:
            path = self.tmp / EPISODES_PATH
            path.parent.mkdir(parents=True, exist_ok=True)
            self.episode_writer = pq.ParquetWriter(path, table.schema)
        self.episode_writer.write_table(table.cast(self.episode_writer.schema))
        self.episode_rows.clear()

    # -- closing -----------------------------------------------------------------------------------------------
    def close(self, extra: dict[str, Any]) -> Path:
        """Write the metadata (``extra`` goes into info.json under ``hypergoal``) and move the folder into place."""
        if self.features is None:
            raise FormatError("no episodes were written; convert a file that holds at least one demo.")
        self._flush_episodes()
        for writer in (self.data_writer, self.episode_writer):
            writer.close()
        for name in self.keys.images.values():
            self.features[name]["info"] = self._video_info(name)
        info = {"codebase_version": CODEBASE_VERSION, "robot_type": self.robot_type,
                "total_episodes": self.num_episodes, "total_frames": self.num_frames, "total_tasks": len(self.tasks),
                "chunks_size": CHUNKS_SIZE, "data_files_size_in_mb": DATA_FILE_MB,
                "video_files_size_in_mb": VIDEO_FILE_MB, "fps": self.fps,
                "splits": {"train": f"0:{self.num_episodes}"}, "data_path": DATA_PATH, "video_path": VIDEO_PATH,
                "features": self.features, "hypergoal": extra}
        (self.tmp / "meta" / "info.json").write_text(json.dumps(info, indent=4))
        stats = {name: s.to_dict(image=self.features[name]["dtype"] == "video") for name, s in self.stats.items()}
        (self.tmp / "meta" / "stats.json").write_text(json.dumps(stats, indent=4))
        self._write_tasks()
        if self.root.exists():
            shutil.rmtree(self.root)
        self.tmp.rename(self.root)
        return self.root

    def _video_info(self, name: str) -> dict[str, Any]:
        probe = probe_video(self.tmp / VIDEO_PATH.format(video_key=name, chunk_index=0, file_index=0))
        return {"video.height": probe["height"], "video.width": probe["width"], "video.codec": probe["codec"],
                "video.pix_fmt": probe["pix_fmt"], "video.is_depth_map": False, "video.fps": self.fps,
                "video.channels": 3, "has_audio": False}

    def _write_tasks(self) -> None:
        """tasks.parquet as pandas writes a frame indexed by the task text (what LeRobot reads back)."""
        names = sorted(self.tasks, key=self.tasks.get)
        table = pa.table({"task_index": pa.array([self.tasks[n] for n in names], pa.int64()),
                          "__index_level_0__": pa.array(names, pa.string())})
        pandas_meta = {"index_columns": ["__index_level_0__"], "column_indexes": [], "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64",
             "metadata": None},
            {"name": None, "field_name": "__index_level_0__", "pandas_type": "unicode", "numpy_type": "object",
             "metadata": None}], "creator": {"library": "pyarrow", "version": pa.__version__},
            "pandas_version": "2.2.3"}
        table = table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()})
        pq.write_table(table, self.tmp / "meta" / "tasks.parquet")

    def abort(self) -> None:
        """Drop the partial folder: nothing is left behind."""
        for writer in (self.data_writer, self.episode_writer):
            if writer is not None:
                writer.close()
        shutil.rmtree(self.tmp, ignore_errors=True)
