"""The install outside the repository: the wheel carries every part and the shipped data, a fresh virtual environment
runs the Quickstart's command from a folder that is not the checkout, and a command whose extra is not installed
says which extra to install in one sentence (exit 1, no traceback)."""

import json
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from importlib.metadata import packages_distributions, version
from pathlib import Path

import pytest
import yaml

from hypergoal import commands

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
PARTS = ("runtime", "drivers", "sim_bridge", "training", "export", "evaluation", "formats")


def _requirement_name(requirement: str) -> str:
    return commands._REQUIREMENT.match(requirement).group(1)


def extra_modules(extra: str) -> set[str]:
    """Top-level modules the requirements of ``extra`` install (self-references such as dev's excluded)."""
    reqs = PYPROJECT["project"]["optional-dependencies"][extra]
    return {commands.import_name(_requirement_name(r)) for r in reqs if not r.startswith("hypergoal")}


def test_every_console_script_starts_through_hypergoal_commands():
    scripts = PYPROJECT["project"]["scripts"]
    for name, target in scripts.items():
        module, _, attribute = target.partition(":")
        assert module == "hypergoal.commands", f"{name} = {target!r}: point it at a Command in hypergoal/commands.py"
        assert getattr(commands, attribute).name == name
    assert set(commands.COMMANDS) == set(scripts)
    extras = set(PYPROJECT["project"]["optional-dependencies"])
    assert {c.needs for c in commands.COMMANDS.values()} - {None} <= extras


def test_every_extra_requirement_maps_to_the_module_it_installs():
    """The import name hypergoal.commands derives for each extra's distribution is one that distribution installs
    (all extras are installed in the dev environment)."""
    installed = packages_distributions()
    for extra, reqs in PYPROJECT["project"]["optional-dependencies"].items():
        for requirement in reqs:
            dist = _requirement_name(requirement)
            if dist == "hypergoal":
                continue
            module = commands.import_name(dist)
            provided_by = {d.lower().replace("_", "-") for d in installed.get(module, [])}
            assert dist.lower().replace("_", "-") in provided_by, (
                f"[{extra}] {dist}: no installed distribution of that name provides a module {module!r}; add it "
                f"to hypergoal.commands.IMPORT_NAMES")


@pytest.mark.parametrize("name", sorted(commands.COMMANDS))
def test_a_command_loads_no_package_of_an_extra_it_does_not_need(name):
    command = commands.COMMANDS[name]
    module = command.target.partition(":")[0]
    extras = PYPROJECT["project"]["optional-dependencies"]
    foreign = set().union(*(extra_modules(e) for e in extras)) - (extra_modules(command.needs) if command.needs
                                                                  else set())
    code = (f"import sys, importlib; importlib.import_module({module!r}); "
            f"print(sorted(set({sorted(foreign)!r}) & {{m.split('.')[0] for m in sys.modules}}))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/", timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]", f"{name} ({module}) loads {proc.stdout.strip()} at start"


BLOCKER = """
import sys
class Blocked:
    @staticmethod
    def find_spec(name, path=None, target=None):
        if name.split('.')[0] in {blocked!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
sys.meta_path.insert(0, Blocked)
from hypergoal.commands import COMMANDS
sys.argv = {argv!r}
sys.exit(COMMANDS[sys.argv[0]]())
"""


def run_without(blocked: set[str], argv: list[str]) -> subprocess.CompletedProcess:
    """A command in a fresh interpreter where ``blocked`` modules cannot be imported, as if their extra were not
    installed (stand-in for the dev environment, which has every extra; the fresh-venv test below has none)."""
    code = BLOCKER.format(blocked=sorted(blocked), argv=argv)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120,
                          env={**os.environ, "MUJOCO_GL": "egl"})


def assert_names_extra(proc: subprocess.CompletedProcess, command: str, extra: str, module: str) -> None:
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == (
        f"error: {command} needs the [{extra}] extra, which is not installed (no module {module!r}); install it "
        f"with pip install 'hypergoal[{extra}]'."), proc.stderr


def test_a_missing_extra_is_one_sentence_naming_it(tmp_path):
    for command in ("hypergoal-collect", "hypergoal-sim", "hypergoal-bridge"):
        assert_names_extra(run_without({"mujoco"}, [command, "--help"]), command, "sim", "mujoco")
    report = tmp_path / "report.json"
    assert_names_extra(run_without({"mujoco"}, ["hypergoal-eval", "--task", "pick_place", "--difficulty", "d0",
                                                "--episodes", "1", "--seed", "0", "--out", str(report)]),
                       "hypergoal-eval", "sim", "mujoco")
    assert not report.exists()
    assert_names_extra(run_without({"mujoco"}, ["hypergoal-run", "--goal", "examples/pick_place/goal.png"]),
                       "hypergoal-run", "sim", "mujoco")
    assert_names_extra(run_without({"torch"}, ["hypergoal-export", "--help"]), "hypergoal-export", "train", "torch")
    # h5py is in [sim] and [train]: each command names its own
    assert_names_extra(run_without({"h5py", "torch"}, ["hypergoal-train", "--data", "x.hdf5", "--out", "m.pt"]),
                       "hypergoal-train", "train", "h5py")


def test_a_missing_extra_under_json_is_one_json_document():
    proc = run_without({"mujoco"}, ["hypergoal-collect", "--json", "--task", "reach"])
    assert proc.returncode == 1
    document = json.loads(proc.stdout)
    assert document["exit_code"] == 1 and "[sim] extra" in document["error"]


def test_a_missing_base_dependency_keeps_its_traceback():
    """A module no extra provides is a broken install or a bug, not a missing extra: the traceback stays."""
    proc = run_without({"numpy"}, ["hypergoal-estop", "--help"])
    assert proc.returncode == 1 and "Traceback" in proc.stderr and "ModuleNotFoundError" in proc.stderr


# -- the wheel --------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """A wheel built from a copy of the checkout's files (what a clone has, plus files not yet committed), so the
    build writes nothing into the repository."""
    src, out = tmp_path_factory.mktemp("src"), tmp_path_factory.mktemp("dist")
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, capture_output=True,
                            check=True).stdout.decode().split("\0")
    for rel in filter(None, listed):
        origin, copy = ROOT / rel, src / rel
        if not origin.is_symlink() and not origin.is_file():
            continue  # deleted in the working tree
        copy.parent.mkdir(parents=True, exist_ok=True)
        if origin.is_symlink():
            copy.symlink_to(os.readlink(origin))
        else:
            shutil.copy2(origin, copy)
    # the dev environment's setuptools when it is new enough for pyproject.toml's [build-system] (no download)
    isolation = [] if int(version("setuptools").split(".")[0]) < 77 else ["--no-build-isolation"]
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", *isolation, "-q", "-w", str(out), str(src)],
                   check=True, capture_output=True, timeout=300)
    (built,) = out.glob("hypergoal-*.whl")
    return built


def test_the_wheel_holds_every_part_the_configs_and_the_shipped_data(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    tops = {n.split("/")[0] for n in names}
    assert tops == {"hypergoal", wheel.name.split("-py3")[0] + ".dist-info"}, tops  # nothing at the top level
    for part in PARTS:
        for path in (ROOT / part).rglob("*.py"):
            assert f"hypergoal/{path.relative_to(ROOT).as_posix()}" in names, path
    for path in (ROOT / "config").rglob("*"):
        if path.is_file() and path.suffix in (".yaml", ".dbc", ".json", ".py"):
            assert f"hypergoal/_config/{path.relative_to(ROOT / 'config').as_posix()}" in names, path
    index = yaml.safe_load((ROOT / "models" / "index.yaml").read_text())
    assert "hypergoal/models/index.yaml" in names
    for variants in index.values():
        for folder in variants.values():
            for path in (ROOT / "models" / folder).iterdir():
                assert f"hypergoal/models/{folder}/{path.name}" in names, path
    for goal in (ROOT / "examples").rglob("*"):
        if goal.is_file():
            assert f"hypergoal/examples/{goal.relative_to(ROOT / 'examples').as_posix()}" in names, goal
    metadata = zipfile.ZipFile(wheel).read(wheel.name.split("-py3")[0] + ".dist-info/METADATA").decode()
    assert "License-Expression: MIT" in metadata


def _venv_run(venv: Path, *argv: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "HYPERGOAL_MODELS", "VIRTUAL_ENV")}
    env.update(MUJOCO_GL="egl", PATH=f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}")
    return subprocess.run([str(venv / "bin" / argv[0]), *argv[1:]], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=timeout)


def test_a_fresh_venv_outside_the_repository_runs_the_quickstart(wheel, tmp_path):
    """Base install: the robot side imports and a sim command names [sim]; with [sim]: the Quickstart's command
    (hypergoal-run --goal examples/pick_place/goal.png) reaches the goal from a folder that is not the checkout."""
    venv, work = tmp_path / "venv", tmp_path / "work"
    work.mkdir()
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=120)
    pip = ("python", "-m", "pip", "install", "-q")
    proc = _venv_run(venv, *pip, str(wheel), cwd=work)
    assert proc.returncode == 0, proc.stderr[-3000:]

    robot_side = ("import pkgutil, importlib, sys, hypergoal, hypergoal.runtime, hypergoal.drivers;"
                  "mods = [m.name for p in (hypergoal, hypergoal.runtime, hypergoal.drivers) "
                  "for m in pkgutil.iter_modules(p.__path__, p.__name__ + '.') if not m.ispkg];"
                  "[importlib.import_module(m) for m in mods];"
                  "from hypergoal.runtime.goal import models_dir; print(len(mods), models_dir())")
    proc = _venv_run(venv, "python", "-c", robot_side, cwd=work)
    assert proc.returncode == 0, proc.stderr[-3000:]
    count, models = proc.stdout.split()
    assert int(count) >= 25 and Path(models).is_relative_to(venv) and (Path(models) / "index.yaml").is_file()
    for folder in ("runtime", "sim_bridge"):
        assert _venv_run(venv, "python", "-c", f"import {folder}", cwd=work).returncode != 0

    assert_names_extra(_venv_run(venv, "hypergoal-run", "--goal", "examples/pick_place/goal.png", cwd=work),
                       "hypergoal-run", "sim", "mujoco")
    assert_names_extra(_venv_run(venv, "hypergoal-collect", "--help", cwd=work), "hypergoal-collect", "sim", "mujoco")
    assert_names_extra(_venv_run(venv, "hypergoal-export", "--help", cwd=work), "hypergoal-export", "train", "torch")

    proc = _venv_run(venv, *pip, f"{wheel}[sim]", cwd=work)
    assert proc.returncode == 0, proc.stderr[-3000:]
    proc = _venv_run(venv, "hypergoal-run", "--goal", "examples/pick_place/goal.png", cwd=work)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "goal" in proc.stdout and not list(work.iterdir())
    proc = _venv_run(venv, "hypergoal-run", "--goal", "examples/stack/goal.png", "--max-steps", "2", "--json", cwd=work)
    assert proc.returncode == 3, proc.stderr[-2000:]  # timeout: no goal in 2 steps
    document = json.loads(proc.stdout)  # exactly one JSON document on stdout
    assert Path(document["bundle"]).is_relative_to(venv) and document["commands_sent"] == 2
