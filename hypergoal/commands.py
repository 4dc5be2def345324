"""The ``hypergoal-*`` console commands (``[project.scripts]`` in pyproject.toml points each at one of these).

A command imports its part only when it starts, so that a part whose extra is not installed (``hypergoal-eval``
without ``[sim]``, ``hypergoal-run --robot sim`` on the robot computer) ends in one sentence that names the extra
to install (exit code 1) instead of a ``ModuleNotFoundError`` traceback. Which extra provides a missing module is
read from the installed package's own metadata, so pyproject.toml's extras stay the one source of truth.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import re
import sys
from dataclasses import dataclass

from hypergoal.cli_util import run_cli
from hypergoal.errors import HypergoalError

#: distributions whose import name is not their normalised distribution name
IMPORT_NAMES = {
    "eclipse-zenoh": "zenoh",
    "python-can": "can",
    "opencv-python-headless": "cv2",
    "pyyaml": "yaml",
    "rerun-sdk": "rerun",
}
_REQUIREMENT = re.compile(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)")
_EXTRA_MARKER = re.compile(r"""extra\s*==\s*["']([^"']+)["']""")


class MissingExtraError(HypergoalError):
    """A command needs a package of an extra that is not installed (exit code 1)."""


def import_name(distribution: str) -> str:
    """The top-level module a distribution installs: ``gymnasium-robotics`` -> ``gymnasium_robotics``."""
    name = re.sub(r"[-_.]+", "-", distribution).lower()
    return IMPORT_NAMES.get(name, name.replace("-", "_"))


def extras_by_module() -> dict[str, list[str]]:
    """Top-level module -> the extras of the installed hypergoal that bring it, in pyproject.toml's order
    (``dev`` last); empty when hypergoal's metadata cannot be read (a source tree that was never installed)."""
    try:
        requirements = importlib.metadata.requires("hypergoal") or []
    except importlib.metadata.PackageNotFoundError:
        return {}
    found: dict[str, list[str]] = {}
    for requirement in requirements:
        name, extra = _REQUIREMENT.match(requirement), _EXTRA_MARKER.search(requirement)
        if name is None or extra is None or name.group(1).lower() == "hypergoal":
            continue
        found.setdefault(import_name(name.group(1)), []).append(extra.group(1))
    return {module: sorted(extras, key=lambda e: e == "dev") for module, extras in found.items()}


def missing_extra_error(command: str, missing_module: str | None, needs: str | None) -> MissingExtraError | None:
    """The one-sentence error for ``missing_module`` (``ModuleNotFoundError.name``), or None when no extra of
    hypergoal provides it (then it is a bug, and the traceback stays). ``needs``: the command's own extra, named
    first when it provides the module."""
    module = (missing_module or "").split(".")[0]
    extras = extras_by_module().get(module)
    if not extras:
        return None
    extra = needs if needs in extras else extras[0]
    return MissingExtraError(f"{command} needs the [{extra}] extra, which is not installed (no module {module!r}); "
                             f"install it with pip install 'hypergoal[{extra}]'.")


@dataclass(frozen=True)
class Command:
    """One console command: ``target`` is ``module:function`` (a ``main(argv=None) -> int``), ``needs`` the extra
    it needs beyond the base install (None: the base install runs it)."""

    name: str
    target: str
    needs: str | None = None

    def __call__(self) -> int:
        module, _, function = self.target.partition(":")
        try:
            return getattr(importlib.import_module(module), function)()
        except ModuleNotFoundError as err:
            error = missing_extra_error(self.name, err.name, self.needs)
            if error is None:
                raise
            return run_cli(_raiser(error), sys.argv[1:])


def _raiser(error: HypergoalError):
    def main(argv: list[str] | None) -> int:
        raise error
    return main


collect = Command("hypergoal-collect", "hypergoal.sim_bridge.collect:main", needs="sim")
sim = Command("hypergoal-sim", "hypergoal.sim_bridge.cli:main", needs="sim")
bridge = Command("hypergoal-bridge", "hypergoal.sim_bridge.bridge:main", needs="sim")
train = Command("hypergoal-train", "hypergoal.training.cli:main", needs="train")
export = Command("hypergoal-export", "hypergoal.export.cli:main", needs="train")
run = Command("hypergoal-run", "hypergoal.runtime.cli:main")  # --robot sim needs [sim]
estop = Command("hypergoal-estop", "hypergoal.drivers.estop:main")
keys = Command("hypergoal-keys", "hypergoal.drivers.keys:main", needs="trust")  # cryptography makes the certificates
evaluate = Command("hypergoal-eval", "hypergoal.evaluation.evaluate:main", needs="sim")
grid = Command("hypergoal-grid", "hypergoal.evaluation.grid:main", needs="sim")
dataset = Command("hypergoal-dataset", "hypergoal.formats.cli:main", needs="formats")

#: every command, by its name on the command line
COMMANDS = {c.name: c for c in (collect, sim, bridge, train, export, run, estop, keys, evaluate, grid,
                                 dataset)}
