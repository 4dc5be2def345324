"""Which LeRobot feature holds which robomimic key: the mapping both directions of the conversion use.

The defaults fit this project's demo files (``hypergoal-collect``); a YAML file with the same fields maps another
dataset's names (docs/lerobot.md has the table and an example).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from hypergoal.config import load_yaml
from hypergoal.errors import HypergoalError
from hypergoal.robot import load_robot


class FormatError(HypergoalError):
    """A dataset folder or file, or a key mapping, cannot be converted as asked (exit code 1)."""


def _default_state_parts() -> tuple[tuple[str, int], ...]:
    return (("joint_pos", load_robot().n_joints), ("gripper", 1))


@dataclass(frozen=True)
class KeyMap:
    """robomimic name -> LeRobot feature name.

    ``images``: camera obs keys (T, H, W, 3) uint8 -> video features. ``state_key``: the LeRobot vector that
    concatenates the ``state_parts`` obs keys in order, each with its width (joint positions [rad], then the
    gripper opening). ``action_key``: the LeRobot name of ``actions``. ``obs_keys``: further per-frame obs copied
    one to one (the simulator's privileged state). ``frame_keys``: per-frame arrays beside ``obs`` (reward, done,
    imitate). The goal has no key: training takes it from a later frame of the same episode's camera.
    """

    images: Mapping[str, str] = field(default_factory=lambda: {"agentview_image": "observation.images.agentview"})
    state_key: str = "observation.state"
    state_parts: tuple[tuple[str, int], ...] = field(default_factory=_default_state_parts)
    action_key: str = "action"
    obs_keys: Mapping[str, str] = field(default_factory=lambda: {
        "eef_pos": "observation.eef_pos", "object_pos": "observation.object_pos", "grasp": "observation.grasp"})
    frame_keys: Mapping[str, str] = field(default_factory=lambda: {
        "rewards": "next.reward", "dones": "next.done", "imitate": "imitate"})

    def __post_init__(self) -> None:
        for name in ("images", "obs_keys", "frame_keys"):
            value = getattr(self, name)
            if not isinstance(value, Mapping) or not all(isinstance(k, str) and k and isinstance(v, str) and v
                                                         for k, v in value.items()):
                raise FormatError(f"key mapping {name} must map robomimic names to LeRobot names, got {value!r}.")
        if not self.images:
            raise FormatError("key mapping images is empty; name at least one camera.")
        for name in ("state_key", "action_key"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                raise FormatError(f"key mapping {name} must be a non-empty feature name, "
                                  f"got {getattr(self, name)!r}.")
        parts = self.state_parts
        if not parts or not all(isinstance(k, str) and k and isinstance(n, int) and not isinstance(n, bool)
                                and n >= 1 for k, n in parts):
            raise FormatError(f"key mapping state_parts must list obs keys with their widths (e.g. joint_pos: 7, "
                              f"gripper: 1), got {parts!r}.")
        lerobot_names = [*self.images.values(), self.state_key, self.action_key, *self.obs_keys.values(),
                         *self.frame_keys.values()]
        doubled = sorted({n for n in lerobot_names if lerobot_names.count(n) > 1})
        if doubled:
            raise FormatError(f"key mapping names LeRobot feature(s) {', '.join(doubled)} more than once; give "
                              f"each robomimic key its own feature.")

    @property
    def state_dim(self) -> int:
        return sum(width for _, width in self.state_parts)

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any]) -> KeyMap:
        """Build from a YAML mapping; unknown fields raise :class:`FormatError`. ``state_parts`` is an ordered
        mapping ``{obs_key: width}``."""
        known = [f.name for f in fields(cls)]
        unknown = sorted(set(raw) - set(known))
        if unknown:
            raise FormatError(f"unknown key mapping field(s) {', '.join(map(str, unknown))}; the fields are: "
                              f"{', '.join(known)}.")
        values = dict(raw)
        if isinstance(values.get("state_parts"), Mapping):
            values["state_parts"] = tuple(values["state_parts"].items())
        for name in ("obs_keys", "frame_keys"):
            if values.get(name, {}) is None:
                values[name] = {}
        return cls(**values)

    @classmethod
    def load(cls, path: Path | str | None) -> KeyMap:
        """The mapping in YAML file ``path``, or the defaults when ``path`` is None."""
        return cls() if path is None else cls.from_dict(load_yaml(path))

    def to_dict(self) -> dict[str, Any]:
        """Plain values; :meth:`from_dict` reads them back."""
        return {"images": dict(self.images), "state_key": self.state_key, "state_parts": dict(self.state_parts),
                "action_key": self.action_key, "obs_keys": dict(self.obs_keys),
                "frame_keys": dict(self.frame_keys)}
