"""Which LeRobot feature holds which robomimic key: the mapping both directions of the conversion use.

The defaults fit this project's demo files (``hypergoal-collect``); a YAML file with the same fields maps another
dataset's names (docs/lerobot.md has the table and an example).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hypergoal.config import load_yaml
from hypergoal.errors import HypergoalError
from hypergoal.robot import load_robot
from hypergoal.schema import Invalid, parse, spec, to_plain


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

    images: dict[str, str] = spec("camera obs key -> LeRobot video feature; at least one camera",
                                  default_factory=lambda: {"agentview_image": "observation.images.agentview"},
                                  min_items=1)
    state_key: str = spec("the LeRobot vector that concatenates the state_parts", default="observation.state")
    state_parts: tuple[tuple[str, int], ...] = spec(
        "obs key -> its width, in the order they are concatenated (joint positions [rad], then the gripper)",
        default_factory=_default_state_parts, pairs=True, min_items=1, items_gt=0)
    action_key: str = spec("the LeRobot name of actions", default="action")
    obs_keys: dict[str, str] = spec("further per-frame obs key -> LeRobot feature, copied one to one",
                                    default_factory=lambda: {"eef_pos": "observation.eef_pos",
                                                             "object_pos": "observation.object_pos",
                                                             "grasp": "observation.grasp"})
    frame_keys: dict[str, str] = spec("per-frame array beside obs -> LeRobot feature",
                                      default_factory=lambda: {"rewards": "next.reward", "dones": "next.done",
                                                               "imitate": "imitate"})

    def check(self) -> None:
        """Every name is non-empty text and every LeRobot feature is named once."""
        for name in ("images", "obs_keys", "frame_keys", "state_parts"):
            pairs = getattr(self, name)
            for key, feature in pairs if name == "state_parts" else pairs.items():
                if not key or not feature:
                    raise Invalid(name, f"maps {key!r} to {feature!r}; give each robomimic key and LeRobot "
                                        f"feature a non-empty name")
        for name in ("state_key", "action_key"):
            if not getattr(self, name):
                raise Invalid(name, "is empty; give the LeRobot feature name")
        lerobot_names = [*self.images.values(), self.state_key, self.action_key, *self.obs_keys.values(),
                         *self.frame_keys.values()]
        doubled = sorted({n for n in lerobot_names if lerobot_names.count(n) > 1})
        if doubled:
            raise Invalid("", f"names LeRobot feature(s) {', '.join(doubled)} more than once; give each robomimic "
                              f"key its own feature")

    @property
    def state_dim(self) -> int:
        return sum(width for _, width in self.state_parts)

    @classmethod
    def from_dict(cls, raw: Any, what: str = "key mapping") -> KeyMap:
        """Build from a YAML mapping; a missing field takes its default, anything wrong raises one
        :class:`FormatError` naming the field. ``state_parts`` is an ordered mapping ``{obs_key: width}``; an empty
        ``obs_keys:`` or ``frame_keys:`` (null) maps none."""
        if isinstance(raw, dict):
            raw = {**raw, **{k: {} for k in ("obs_keys", "frame_keys") if k in raw and raw[k] is None}}
        return parse(cls, raw, what=what, hint="docs/lerobot.md lists the fields", error=FormatError)

    @classmethod
    def load(cls, path: Path | str | None) -> KeyMap:
        """The mapping in YAML file ``path``, or the defaults when ``path`` is None."""
        return cls() if path is None else cls.from_dict(load_yaml(path), what=f"key mapping {path}")

    def to_dict(self) -> dict[str, Any]:
        """Plain values; :meth:`from_dict` reads them back."""
        return to_plain(self)
