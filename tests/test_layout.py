"""Project layout rules: README and CI run the same test command; the parts install as one namespace; every
dependency rule of docs/design.md holds on full module names."""

import ast
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import hypergoal.sim_bridge

ROOT = Path(__file__).resolve().parents[1]
DESIGN = ROOT / "docs" / "design.md"
#: part module -> its folder in the repository (the core is hypergoal/ without the links to the parts)
FOLDERS = {"hypergoal": "hypergoal", "hypergoal._config": "config", "hypergoal.drivers": "drivers",
           "hypergoal.runtime": "runtime", "hypergoal.sim_bridge": "sim_bridge", "hypergoal.training": "training",
           "hypergoal.export": "export", "hypergoal.evaluation": "evaluation", "hypergoal.formats": "formats"}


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
    for folder in ("sim_bridge", "runtime", "training", "config"):
        proc = subprocess.run([sys.executable, "-c", f"import {folder}"], cwd="/", capture_output=True)
        assert proc.returncode != 0, f"{folder} must not be importable as a top-level module"


def test_each_part_is_linked_from_the_core_folder():
    """hypergoal/<part> -> ../<folder>: what setuptools discovers and what static analysers resolve by path."""
    for module, folder in FOLDERS.items():
        if module == "hypergoal":
            continue
        link = ROOT / "hypergoal" / module.split(".")[1]
        assert link.is_symlink() and link.readlink() == Path("..", folder), link
    for data in ("models", "examples"):
        assert (ROOT / "hypergoal" / data).readlink() == Path("..", data)
    linked = {p.name for p in (ROOT / "hypergoal").iterdir() if p.is_symlink()}
    packages = {p.name for p in ROOT.iterdir() if (p / "__init__.py").is_file() and p.name not in ("hypergoal",
                                                                                                 "tests", "bench")}
    assert {"_config" if name == "config" else name for name in packages} <= linked, "a part is not linked"


# -- the dependency table of docs/design.md ---------------------------------------------------------------------

@dataclass(frozen=True)
class Rule:
    part: str
    may_import: frozenset[str]
    never_imports: frozenset[str]


def _cells(line: str) -> list[list[str]]:
    return [re.findall(r"`([^`]+)`", cell) for cell in line.strip().strip("|").split("|")]


def _table_after(heading_text: str, first_column: str) -> list[list[list[str]]]:
    text = DESIGN.read_text()
    section = text.split(heading_text, 1)[1]
    rows, started = [], False
    for line in section.splitlines():
        if line.startswith(f"| {first_column} |"):
            started = True
        elif started and line.startswith("| ---"):
            continue
        elif started and line.startswith("|"):
            rows.append(_cells(line))
        elif started:
            break
    assert rows, f"docs/design.md has no table starting '| {first_column} |' under {heading_text!r}"
    return rows


def design_rules() -> dict[str, Rule]:
    rules = {}
    for part, may, never in _table_after("## Dependency rules", "part"):
        (name,) = part
        rules[name] = Rule(name, frozenset(may), frozenset(never))
    return rules


def design_exceptions() -> dict[tuple[str, str], str]:
    """(importing module, imported module) -> the one function the import may stand in."""
    rows = [r for r in _table_after("## Dependency rules", "module") if len(r) == 4]
    return {(module, imported): function for (module,), (imported,), (function,), _ in rows}


def test_the_design_table_covers_every_part_and_points_one_way():
    rules = design_rules()
    assert set(rules) == set(FOLDERS) - {"hypergoal._config"}
    for rule in rules.values():
        assert rule.may_import <= set(rules), rule
    done: set[str] = set()
    while len(done) < len(rules):  # peel off parts whose allowed imports are all done: no cycle
        ready = {n for n, r in rules.items() if n not in done and r.may_import <= done}
        assert ready, f"the allowed imports of {sorted(set(rules) - done)} form a cycle"
        done |= ready


@dataclass(frozen=True)
class Import:
    module: str  # the full name imported (for `from a.b import c`: a.b.c when that is a module, else a.b)
    source: str  # the importing module
    function: str | None  # the innermost enclosing function, None at module level
    where: str


def _module_name(path: Path) -> str:
    folder = path.relative_to(ROOT).parts[0]
    part = next(m for m, f in FOLDERS.items() if f == folder)
    rest = path.relative_to(ROOT / folder).with_suffix("").parts
    rest = rest[:-1] if rest[-1] == "__init__" else rest
    return ".".join((part, *rest))


def _is_module(name: str) -> bool:
    """Whether a hypergoal.* name is a module or package of the repository (not a name defined in one)."""
    part = max((m for m in FOLDERS if name == m or name.startswith(m + ".")), key=len, default=None)
    if part is None:
        return False
    path = (ROOT / FOLDERS[part]).joinpath(*name.split(".")[len(part.split(".")):])
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def project_imports() -> list[Import]:
    """Every import statement of every part, relative ones resolved, with the function it stands in."""
    found = []
    for folder in FOLDERS.values():
        for path in sorted((ROOT / folder).rglob("*.py")):
            if (ROOT / "hypergoal") in path.parents and path.parent != ROOT / "hypergoal":
                continue  # reached through a link from the core folder: counted under its own folder
            source = _module_name(path)
            package = source if path.name == "__init__.py" else source.rsplit(".", 1)[0]
            tree = ast.parse(path.read_text())

            def visit(node, function):
                for child in ast.iter_child_nodes(node):
                    inner = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else function
                    where = f"{path.relative_to(ROOT)}:{getattr(child, 'lineno', '?')}"
                    if isinstance(child, ast.Import):
                        found.extend(Import(a.name, source, function, where) for a in child.names)
                    elif isinstance(child, ast.ImportFrom):
                        base = child.module or ""
                        if child.level:
                            anchor = package.split(".")[: len(package.split(".")) - child.level + 1]
                            base = ".".join(anchor + ([base] if base else []))
                        for alias in child.names:
                            full = f"{base}.{alias.name}"
                            name = full if base.startswith("hypergoal") and _is_module(full) else base
                            found.append(Import(name, source, function, where))
                    visit(child, inner)

            visit(tree, None)
    assert len(found) > 200, "the import scan found too few imports"
    return found


def part_of(module: str) -> str:
    """The part a project module belongs to: hypergoal.runtime.loop -> hypergoal.runtime; core modules and the
    config data -> hypergoal."""
    parts = [m for m in FOLDERS if m != "hypergoal" and (module == m or module.startswith(m + "."))]
    return "hypergoal" if not parts or parts[0] == "hypergoal._config" else parts[0]


def test_every_import_follows_the_dependency_table():
    rules, exceptions = design_rules(), design_exceptions()
    broken, used_exceptions = [], set()
    for imp in project_imports():
        top = imp.module.split(".")[0]
        rule = rules[part_of(imp.source)]
        if top in rule.never_imports:
            broken.append(f"{imp.where}: {imp.source} imports {imp.module} ({rule.part} never imports {top})")
        if top != "hypergoal":
            continue
        target = part_of(imp.module)
        if target == rule.part or target in rule.may_import:
            continue
        allowed_in = exceptions.get((imp.source, imp.module))
        if allowed_in is not None and imp.function == allowed_in:
            used_exceptions.add((imp.source, imp.module))
            continue
        broken.append(f"{imp.where}: {imp.source} imports {imp.module} ({rule.part} may import "
                      f"{sorted(rule.may_import) or 'no other part'})")
    assert not broken, "\n".join(broken)
    assert used_exceptions == set(exceptions), f"exceptions no code uses any more: {set(exceptions) - used_exceptions}"


def test_the_scan_sees_full_module_names():
    """A wrong scan (first names only, relative imports dropped, nesting ignored) would pass every rule above."""
    imports = {(i.source, i.module, i.function) for i in project_imports()}
    assert ("hypergoal.runtime.cli", "hypergoal.sim_bridge.sim_driver", "build_arm") in imports
    assert ("hypergoal.sim_bridge.sim_driver", "hypergoal.drivers.arm", None) in imports
    assert ("hypergoal.export.parity", "hypergoal.runtime.target_mlp", None) in imports
    assert part_of("hypergoal.sim_bridge.sim_driver") == "hypergoal.sim_bridge"
    assert part_of("hypergoal.errors") == part_of("hypergoal._config") == "hypergoal"


def test_robot_side_modules_load_neither_torch_mujoco_nor_workstation_parts():
    """Importing every module of the core, drivers and runtime in a fresh interpreter."""
    code = ("import sys, pkgutil, importlib, hypergoal, hypergoal.runtime, hypergoal.drivers;"
            "mods = [m.name for p in (hypergoal, hypergoal.runtime, hypergoal.drivers) "
            "for m in pkgutil.iter_modules(p.__path__, p.__name__ + '.') if not m.ispkg];"
            "[importlib.import_module(m) for m in mods];"
            "assert len(mods) >= 25, mods;"
            "bad = {'torch', 'mujoco'} & set(sys.modules);"
            "bad |= {m for m in sys.modules if m.split('.')[:2] in (['hypergoal', 'sim_bridge'], "
            "['hypergoal', 'training'], ['hypergoal', 'export'], ['hypergoal', 'evaluation'])};"
            "print(sorted(bad)); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/")
    assert proc.returncode == 0, proc.stdout + proc.stderr
