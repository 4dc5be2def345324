"""Writes demos in the robomimic / MimicGen HDF5 layout (DESIGN §4), atomically.

``data/demo_K/obs/<key>`` per frame, ``data/demo_K/actions`` (T, 8), ``rewards`` (T,) (1 where the task is done),
``dones`` (T,) (1 on the last frame), ``imitate`` (T,) uint8 (0 for the actions of a demonstrated missed grasp,
which training skips), attrs ``num_samples``, ``seed``, ``target``, ``missed_grasp`` and, for a demo collected
with ``--randomize``, ``scene_draw`` (JSON, :class:`hypergoal.goal_scene.SceneDraw`), and for a task with a
mixture of goals (tabletop) ``goal_kind`` and ``goal`` (JSON: kind and objects); env metadata as JSON in
``data.attrs["env_args"]``; ``mask/train`` and ``mask/valid`` list demo names (a ``VALID_FRACTION`` of them
valid). The file is written under a temporary name and renamed into place by :meth:`DemoWriter.close`, so a reader
never sees a half-written file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from hypergoal.errors import HypergoalError
from hypergoal.goal_scene import SceneDraw
from hypergoal.partial_file import open_partial
from hypergoal.schema import parse
from hypergoal.sim_bridge.episode import Episode

IMAGE_KEY = "agentview_image"
VALID_FRACTION = 0.1
IMAGE_GZIP_LEVEL = 4


class DemoWriter:
    """Appends :class:`Episode` s to a new HDF5 file at ``path`` (refuses an existing one unless ``force``)."""

    def __init__(self, path: Path | str, env_args: dict[str, Any], *, force: bool = False, split_seed: int = 0):
        self.path = Path(path)
        self.tmp_path, self.file = open_partial(self.path, lambda p: h5py.File(p, "w"), force=force, option="--out")
        self.data = self.file.create_group("data")
        self.data.attrs["env_args"] = json.dumps(env_args)
        self.split_seed = split_seed
        self.names: list[str] = []
        self.total = 0
        self.missed_grasps = 0  # demos stored with a demonstrated missed grasp

    def add(self, ep: Episode) -> str:
        """Store one demo; returns its name (``demo_K``)."""
        name = f"demo_{len(self.names)}"
        grp = self.data.create_group(name)
        grp.attrs.update({"num_samples": ep.num_samples, "seed": ep.seed, "target": ep.target, "task": ep.task,
                          "difficulty": ep.difficulty, "action_noise_rad": ep.action_noise_rad,
                          "missed_grasp": ep.miss_offset_m is not None})
        if ep.scene_draw is not None:
            grp.attrs["scene_draw"] = json.dumps(ep.scene_draw, sort_keys=True)
        if ep.goal is not None:  # a task with a mixture of goals (tabletop): the goal drawn
            grp.attrs.update({"goal_kind": ep.goal["kind"], "goal": json.dumps(ep.goal, sort_keys=True)})
        grp.create_dataset("actions", data=ep.actions)
        grp.create_dataset("rewards", data=ep.success.astype(np.float32))
        grp.create_dataset("dones", data=(np.arange(ep.num_samples) == ep.num_samples - 1).astype(np.uint8))
        grp.create_dataset("imitate", data=ep.imitate.astype(np.uint8))
        obs = grp.create_group("obs")
        obs.create_dataset(IMAGE_KEY, data=ep.images, chunks=(1, *ep.images.shape[1:]), compression="gzip",
                           compression_opts=IMAGE_GZIP_LEVEL)
        for key in ("joint_pos", "gripper", "eef_pos", "object_pos", "grasp"):
            obs.create_dataset(key, data=getattr(ep, key))
        self.names.append(name)
        self.total += ep.num_samples
        self.missed_grasps += ep.miss_offset_m is not None
        self.file.flush()
        return name

    def close(self, extra_attrs: dict[str, Any] | None = None) -> Path:
        """Write the train/valid masks, the total frame count and ``extra_attrs`` on ``data``, then move the file
        into place; returns its path. The split is drawn from ``split_seed``."""
        rng = np.random.default_rng(self.split_seed)
        order = rng.permutation(len(self.names))
        n_valid = int(round(VALID_FRACTION * len(self.names))) if len(self.names) > 1 else 0
        valid = sorted((self.names[i] for i in order[:n_valid]), key=lambda n: int(n.split("_")[1]))
        valid_set = set(valid)
        train = [n for n in self.names if n not in valid_set]
        mask = self.file.create_group("mask")
        mask.create_dataset("train", data=np.array(train, dtype="S"))
        mask.create_dataset("valid", data=np.array(valid, dtype="S"))
        self.data.attrs["total"] = self.total
        for key, value in (extra_attrs or {}).items():
            self.data.attrs[key] = value
        self.file.close()
        os.replace(self.tmp_path, self.path)
        return self.path

    def abort(self) -> None:
        """Drop the partial file: nothing is left behind."""
        try:
            self.file.close()
        finally:
            self.tmp_path.unlink(missing_ok=True)


def read_scene_draw(demo: h5py.Group) -> SceneDraw | None:
    """The scene randomisation demo group ``demo`` was rendered under, validated by its schema; None for a demo
    collected without ``--randomize``. A malformed attribute is a HypergoalError in one sentence."""
    raw = demo.attrs.get("scene_draw")
    if raw is None:
        return None
    where = f"the scene_draw attribute of {demo.file.filename}:{demo.name}"
    try:
        value = json.loads(raw.decode() if isinstance(raw, bytes) else str(raw))
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise HypergoalError(f"{where} is not valid JSON; collect the demo again.") from None
    return parse(SceneDraw, value, what=where, hint="collect the demo again", error=HypergoalError)
