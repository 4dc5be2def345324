"""The MuJoCo side: the simulated Panda tabletop, its tasks, scripted experts and demo collection.

Never imports torch. ``MUJOCO_GL`` is set to ``egl`` (headless rendering) before mujoco is imported
when the user has not chosen a backend.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
