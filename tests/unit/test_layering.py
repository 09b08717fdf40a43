"""The dependency rules of the design hold in the source: checked from the import statements.

The planner core never imports MAVLink (or the link, or any file format); the link never imports
the planner; heavy libraries are imported only by the module that owns them.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "scoutgcs"

PLANNER_CORE = [
    "trajectory.py",
    "planning",
    "maps",
    "app/pipeline.py",
    "app/bandplan.py",
    "app/timeplan.py",
    "tasks",
]
MAVLINK_WORLD = ("pymavlink", "mavsdk", "scoutgcs.link", "scoutgcs.mission")
PLANNER_WORLD = (
    "scoutgcs.planning",
    "scoutgcs.app",
    "scoutgcs.maps",
    "scoutgcs.tasks",
    "scoutgcs.fleet",
)
OWNERS = {
    "osqp": {"planning/altitude.py"},
    "pymap3d": {"mission/geo.py"},
    "matplotlib": {"app/render.py", "app/render_tasks.py"},
    "pyogrio": {"geodata/vector.py"},
    "fastkml": {"mission/formats/kml.py"},
}


def _modules(relative: str) -> list[Path]:
    path = PACKAGE / relative
    found = sorted(path.rglob("*.py")) if path.is_dir() else [path]
    assert found and all(p.is_file() for p in found), f"{relative}: no such module"
    return found


def _imports(path: Path, package_root: Path = PACKAGE) -> set[str]:
    """Absolute names imported anywhere in ``path``; relative imports are resolved first."""
    names: set[str] = set()
    package = [package_root.name, *path.relative_to(package_root).parent.parts]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            base = package[: len(package) - (node.level - 1)]
            if node.module:
                names.add(".".join([*base, node.module]))
            else:  # from . import x: each x may be a module
                names.update(".".join([*base, alias.name]) for alias in node.names)
    return names


def _offending(paths: list[Path], forbidden: tuple[str, ...]) -> list[str]:
    return [
        f"{p.relative_to(PACKAGE)} imports {name}"
        for p in paths
        for name in sorted(_imports(p))
        if any(name == f or name.startswith(f + ".") for f in forbidden)
    ]


@pytest.mark.parametrize("part", PLANNER_CORE)
def test_planner_core_never_imports_mavlink_the_link_or_the_formats(part: str) -> None:
    assert _offending(_modules(part), MAVLINK_WORLD) == []


def test_the_objectives_sit_below_the_pipeline_that_picks_one() -> None:
    # pipeline -> timeplan -> bandplan and pipeline -> bandplan: no arrow back up, no cycle.
    stages = _modules("app/bandplan.py") + _modules("app/timeplan.py")
    assert _offending(stages, ("scoutgcs.app.pipeline",)) == []
    assert _offending(_modules("app/bandplan.py"), ("scoutgcs.app.timeplan",)) == []


@pytest.mark.parametrize("part", ["planning", "tasks"])
def test_planning_and_tasks_never_reach_up_into_the_app(part: str) -> None:
    # The tasks build on the planner's query (planning/problem.py), not on the app that wires it.
    assert _offending(_modules(part), ("scoutgcs.app", "scoutgcs.cli", "scoutgcs.fleet")) == []


def test_link_never_imports_the_planner() -> None:
    assert _offending(_modules("link"), PLANNER_WORLD) == []


def test_mission_half_never_imports_the_planner() -> None:
    assert _offending(_modules("mission"), PLANNER_WORLD) == []


@pytest.mark.parametrize("library", sorted(OWNERS))
def test_heavy_libraries_are_imported_only_by_their_owner(library: str) -> None:
    users = {
        str(p.relative_to(PACKAGE))
        for p in PACKAGE.rglob("*.py")
        if any(n == library or n.startswith(library + ".") for n in _imports(p))
    }
    assert users <= OWNERS[library]


def test_the_rule_checker_sees_imports_inside_functions(tmp_path: Path) -> None:
    probe = tmp_path / "probe.py"
    probe.write_text("def f():\n    from pymavlink import mavutil\n", encoding="utf-8")
    assert _imports(probe, tmp_path) == {"pymavlink"}


def test_the_rule_checker_resolves_relative_imports(tmp_path: Path) -> None:
    pkg = tmp_path / "scoutgcs" / "planning"
    pkg.mkdir(parents=True)
    probe = pkg / "probe.py"
    probe.write_text("from ..link import client\nfrom . import base\n", encoding="utf-8")
    assert _imports(probe, tmp_path / "scoutgcs") == {"scoutgcs.link", "scoutgcs.planning.base"}
