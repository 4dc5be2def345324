"""Conversion between the project's robomimic-layout HDF5 and LeRobot v3.0 folders, both ways, one demo at a time.

Each episode is read, mapped through a :class:`KeyMap` and written before the next is read, so peak memory is one
episode whatever the dataset's length. What a LeRobot dataset cannot hold in its own terms (env metadata, demo
attributes, the validation split) travels under ``hypergoal`` in ``meta/info.json`` and in the episodes' ``hypergoal.attrs``
column, so a file converted there and back keeps them.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from hypergoal.formats.keys import FormatError, KeyMap
from hypergoal.formats.lerobot_reader import EpisodeMeta, LeRobotReader
from hypergoal.formats.lerobot_writer import ATTRS_COLUMN, LeRobotWriter
from hypergoal.formats.robomimic import Demo, RobomimicReader, RobomimicWriter
from hypergoal.formats.video import VideoSettings


def _fps_of(env_args: str, fps: int | None) -> int:
    """``fps``, else the control rate [Hz] the demos were recorded at (``env_args.env_kwargs.control_hz``)."""
    if fps is None:
        try:
            fps = json.loads(env_args).get("env_kwargs", {}).get("control_hz")
        except (ValueError, AttributeError):
            fps = None
        if fps is None:
            raise FormatError("the demo file does not say its control rate (env_args.env_kwargs.control_hz); pass "
                              "--fps with the rate the demos were recorded at [Hz].")
    if float(fps) != int(fps) or int(fps) < 1:
        raise FormatError(f"LeRobot datasets need a whole, positive frame rate, got {fps} Hz; pass --fps.")
    return int(fps)


def to_lerobot(src: Path, out: Path, keys: KeyMap, video: VideoSettings, *, fps: int | None = None,
               force: bool = False) -> dict[str, Any]:
    """Convert demo file ``src`` into the LeRobot folder ``out``; returns a summary."""
    with RobomimicReader(src) as reader:
        writer = LeRobotWriter(out, _fps_of(reader.env_args, fps), keys, video, force=force)
        try:
            for name in reader.names:
                writer.add(reader.demo(name))
            held_out = set(reader.valid_names)
            writer.close({"env_args": reader.env_args, "data_attrs": reader.data_attrs, "keys": keys.to_dict(),
                          "valid_episodes": [i for i, n in enumerate(reader.names) if n in held_out]})
        except BaseException:
            writer.abort()
            raise
    return {"from": str(src), "to": str(out), "format": "lerobot", "episodes": writer.num_episodes,
            "frames": writer.num_frames, "fps": writer.fps, "cameras": list(keys.images.values()),
            "codec": video.codec, "crf": video.crf}


def resolve_keys(reader: LeRobotReader, keys: KeyMap) -> KeyMap:
    """``keys`` fitted to the dataset: its only camera stands in for a mapped camera it lacks; the vector features
    the mapping needs must be there, the optional ones are kept where present."""
    images = dict(keys.images)
    for source, camera in keys.images.items():
        if camera not in reader.cameras:
            if len(images) == 1 and len(reader.cameras) == 1:
                images[source] = reader.cameras[0]
            else:
                raise FormatError(f"{reader.root} has no camera {camera!r} (cameras: "
                                  f"{', '.join(reader.cameras) or 'none'}); set images in the key mapping.")
    for setting in ("state_key", "action_key"):
        name = getattr(keys, setting)
        if name not in reader.features:
            raise FormatError(f"{reader.root} has no feature {name!r} (features: {', '.join(reader.features)}); set "
                              f"{setting} in the key mapping.")
    state_shape = reader.features[keys.state_key]["shape"]
    if list(state_shape) != [keys.state_dim]:
        raise FormatError(f"{keys.state_key} of {reader.root} has shape {list(state_shape)} but the key mapping's "
                          f"state_parts {dict(keys.state_parts)} add up to {keys.state_dim}; set state_parts to the "
                          f"widths of that vector (joint positions first, then the gripper).")
    return dataclasses.replace(
        keys, images=images,
        obs_keys={k: v for k, v in keys.obs_keys.items() if v in reader.features},
        frame_keys={k: v for k, v in keys.frame_keys.items() if v in reader.features})


def demo_from_episode(reader: LeRobotReader, meta: EpisodeMeta, keys: KeyMap, tasks: dict[int, str]) -> Demo:
    """One LeRobot episode as a :class:`Demo` in robomimic names (``keys`` from :func:`resolve_keys`)."""
    vector_names = [keys.state_key, keys.action_key, *keys.obs_keys.values(), *keys.frame_keys.values()]
    columns = reader.frames(meta, [*vector_names, "task_index"])
    frames = meta.length
    state = columns[keys.state_key].reshape(frames, -1)
    obs: dict[str, np.ndarray] = {}
    start = 0
    for source, width in keys.state_parts:
        obs[source] = np.ascontiguousarray(state[:, start:start + width])
        start += width
    for source, camera in keys.images.items():
        obs[source] = reader.camera(meta, camera)
    for source, name in keys.obs_keys.items():
        obs[source] = columns[name].reshape(frames, -1)
    arrays = {"actions": columns[keys.action_key].reshape(frames, -1)}
    for source, name in keys.frame_keys.items():
        arrays[source] = columns[name]
    task = meta.tasks[0] if meta.tasks else tasks.get(int(columns["task_index"][0]), "")
    attrs = json.loads(meta.row.get(ATTRS_COLUMN) or "{}")
    attrs.setdefault("task", task)
    return Demo(obs=obs, arrays=arrays, attrs=attrs, task=task)


def to_robomimic(src: Path, out: Path, keys: KeyMap, *, force: bool = False) -> dict[str, Any]:
    """Convert the LeRobot folder ``src`` into demo file ``out``; returns a summary."""
    reader = LeRobotReader(src)
    keys = resolve_keys(reader, keys)
    extra = reader.extra
    env_args = extra.get("env_args") or json.dumps(
        {"env_name": Path(src).name, "type": "lerobot", "env_kwargs": {"control_hz": reader.fps}})
    held_out = set(extra.get("valid_episodes", []))
    writer = RobomimicWriter(out, env_args, force=force)
    valid_names = []
    try:
        tasks = reader.tasks()
        for meta in reader.episodes():
            name = writer.add(demo_from_episode(reader, meta, keys, tasks))
            if meta.index in held_out:
                valid_names.append(name)
        writer.close(valid_names, extra.get("data_attrs", {}))
    except BaseException:
        writer.abort()
        raise
    mapped = {*keys.images.values(), keys.state_key, keys.action_key, *keys.obs_keys.values(),
              *keys.frame_keys.values(), "timestamp", "frame_index", "episode_index", "index", "task_index"}
    return {"from": str(src), "to": str(out), "format": "robomimic", "episodes": len(writer.names),
            "frames": writer.total, "fps": reader.fps, "keys": keys.to_dict(),
            "ignored_features": sorted(set(reader.features) - mapped)}
