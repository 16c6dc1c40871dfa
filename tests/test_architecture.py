"""The package's rooms and the one direction of imports (docs/architecture.md): the
import-linter contracts in pyproject.toml hold, they catch an upward import, and no module
imports another in a circle (lazy imports inside functions included)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

REPO = Path(__file__).resolve().parents[1]
LINT_IMPORTS = Path(sys.executable).parent / "lint-imports"


def _lint(cwd: Path, pythonpath: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(LINT_IMPORTS), "--no-cache"], capture_output=True, text=True,
                          cwd=cwd, env={"PYTHONPATH": str(pythonpath), "PATH": "/usr/bin:/bin"},
                          timeout=120)


def test_import_contracts_hold():
    out = _lint(REPO, REPO)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "7 kept, 0 broken" in out.stdout


@pytest.mark.parametrize(("module", "upward"), [
    ("gait/memory.py", "from hexgait.study.measures import deviation"),  # gait -> study
    ("sim/world.py", "from hexgait.hardware import protocol"),  # sibling rooms
    ("hardware/robot.py", "import hexgait.sim.world"),  # only the virtual body may
    ("names.py", "import hexgait.gait.associatron"),  # the foundation imports nothing above
    ("sim/world.py", "import gymnasium"),  # only the environment needs the gym extra
    ("study/experiments/simulate.py", "import hexgait.env"),  # study and env: siblings
    # inside study: the engine knows no experiment, the views none either
    ("study/engine/runner.py", "from hexgait.study.experiments import recall"),
    ("study/engine/plan.py", "from hexgait.study.views import plots"),
    ("study/views/video.py", "from hexgait.study.experiments import sensor_sweep"),
    ("study/rundata/check.py", "from hexgait.study.experiments import registry"),
    ("study/measures/statistics.py", "from hexgait.study.engine import table"),
])
def test_an_upward_import_breaks_the_contract(tmp_path, module, upward):
    shutil.copytree(REPO / "hexgait", tmp_path / "hexgait",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    target = tmp_path / "hexgait" / module
    target.write_text(target.read_text() + f"\n\ndef _upward():\n    {upward}\n")
    out = _lint(tmp_path, tmp_path)
    assert out.returncode == 1, out.stdout
    assert "1 broken" in out.stdout or "2 broken" in out.stdout


def _cycles(graph: grimp.ImportGraph) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0
    for root in sorted(graph.modules):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.find_modules_directly_imported_by(root))))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.find_modules_directly_imported_by(
                        child)))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
    return found


def test_no_module_imports_in_a_circle():
    graph = grimp.build_graph("hexgait", cache_dir=None)
    assert len(graph.modules) > 40
    assert _cycles(graph) == []


def test_the_cycle_finder_finds_a_planted_circle():
    graph = grimp.ImportGraph()
    for name in ("p.a", "p.b", "p.c", "p.d"):
        graph.add_module(name)
    graph.add_import(importer="p.a", imported="p.b")
    graph.add_import(importer="p.b", imported="p.c")
    graph.add_import(importer="p.c", imported="p.a")
    graph.add_import(importer="p.d", imported="p.a")
    assert _cycles(graph) == [["p.a", "p.b", "p.c"]]


def test_each_room_is_a_folder():
    rooms = {p.name for p in (REPO / "hexgait").iterdir()
             if p.is_dir() and (p / "__init__.py").exists()}
    assert rooms == {"gait", "sim", "hardware", "study", "env", "cli"}
    flat = {p.stem for p in (REPO / "hexgait").glob("*.py")} - {"__init__"}
    assert flat == {"names", "config", "config_docs", "reading", "runs", "columns"}


def test_study_is_in_rooms_of_modules_under_500_lines():
    study = REPO / "hexgait" / "study"
    rooms = {p.name for p in study.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert rooms == {"engine", "experiments", "views", "rundata", "measures"}
    assert [p.name for p in study.glob("*.py")] == ["__init__.py"]
    sizes = {p.relative_to(study).as_posix(): len(p.read_text().splitlines())
             for p in study.rglob("*.py")}
    assert len(sizes) > 25
    assert {name: n for name, n in sizes.items() if n > 500} == {}


def test_gait_memory_is_a_gait_controller(memory):
    from hexgait.gait.controller import GaitController

    assert isinstance(memory, GaitController)
    batch = memory.complete_batch(memory.codec.decode_state(memory.cue_of(0)).angles[None],
                                  memory.codec.decode_state(memory.cue_of(0)).touch[None],
                                  [memory.codec.decode_state(memory.cue_of(0)).distance_m])
    one = memory.complete(memory.codec.decode_state(memory.cue_of(0)))
    assert len(batch) == 1 and batch[0].nearest == one.nearest == 0
    assert batch[0].similarity == one.similarity == 1.0
