"""Project layout rules: README and CI run the same test command; import boundaries hold."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import hypergoal.sim_bridge

ROOT = Path(__file__).resolve().parents[1]


def readme_command(marker: str) -> str:
    text = (ROOT / "README.md").read_text()
    match = re.search(rf"<!-- {marker} -->\s*```(?:sh|bash)?\n(.+?)\n```", text, re.S)
    assert match, f"README.md has no command block after <!-- {marker} -->"
    return match.group(1).strip()


def test_ci_runs_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text()
    assert readme_command("test-command") in ci


def test_quickstart_has_exactly_two_commands():
    main_job = readme_command("main-command")
    test = readme_command("test-command")
    assert "\n" not in main_job and "\n" not in test
    assert "pip install" in main_job and "pip install" in test


def test_folders_are_installed_as_one_namespace():
    assert Path(hypergoal.sim_bridge.__file__).resolve().parent == ROOT / "sim_bridge"
    proc = subprocess.run([sys.executable, "-c", "import sim_bridge"], cwd="/", capture_output=True)
    assert proc.returncode != 0, "sim_bridge must not be importable as a top-level module"


def _imports(folder: Path) -> set[str]:
    names = set()
    for path in folder.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(a.name.split(".")[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split(".")[0])
    return names


def test_sim_bridge_never_imports_torch():
    assert "torch" not in _imports(ROOT / "sim_bridge")


def test_runtime_and_drivers_import_neither_torch_nor_mujoco():
    for folder in ("runtime", "drivers", "hypergoal"):
        assert not {"torch", "mujoco"} & _imports(ROOT / folder), folder
    code = ("import sys, pkgutil, importlib, hypergoal.runtime, hypergoal.drivers, hypergoal.robot, hypergoal.config;"
            "mods = [m.name for p in (hypergoal.runtime, hypergoal.drivers) "
            "for m in pkgutil.iter_modules(p.__path__, p.__name__ + '.')];"
            "[importlib.import_module(m) for m in mods];"
            "assert len(mods) >= 8, mods;"
            "bad = {'torch', 'mujoco'} & set(sys.modules); print(sorted(bad)); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
