"""Task registry: ``get_task(name)`` names the known tasks when a name is wrong."""

from __future__ import annotations

from hypergoal.errors import UsageError
from hypergoal.sim_bridge.tasks.base import DIFFICULTIES, Difficulty, Scene, Task, load_difficulty
from hypergoal.sim_bridge.tasks.drawer import Drawer
from hypergoal.sim_bridge.tasks.pick_place import PickPlace
from hypergoal.sim_bridge.tasks.reach import Reach
from hypergoal.sim_bridge.tasks.stack import Stack
from hypergoal.sim_bridge.tasks.sweep import Sweep
from hypergoal.sim_bridge.tasks.tabletop import Tabletop

TASKS: dict[str, type[Task]] = {cls.name: cls for cls in (PickPlace, Stack, Sweep, Drawer, Reach, Tabletop)}
#: the four manipulation tasks of the method (reach is for smoke tests; tabletop mixes the four in one scene)
MANIPULATION_TASKS = ("pick_place", "stack", "sweep", "drawer")


def get_task(name: str) -> Task:
    """A fresh instance of the task called ``name``."""
    if name not in TASKS:
        raise UsageError(f"unknown task {name!r}; tasks are: {', '.join(TASKS)}.")
    return TASKS[name]()


def check_difficulty(name: str) -> str:
    """``name`` if it is a known difficulty, else a UsageError that lists them."""
    if name not in DIFFICULTIES:
        raise UsageError(f"unknown difficulty {name!r}; difficulties are: {', '.join(DIFFICULTIES)}.")
    return name


__all__ = ["DIFFICULTIES", "Difficulty", "MANIPULATION_TASKS", "Scene", "TASKS", "Task", "check_difficulty",
           "get_task", "load_difficulty"]
