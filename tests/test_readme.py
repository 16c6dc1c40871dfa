"""The README's "Using it from Python" example runs as printed and says what its comments
claim, so the README follows the package's layout."""

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_python_example_runs_and_prints_what_it_says():
    (code,) = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, str(README), "exec"), {})
    lines = out.getvalue().split("\n")
    assert lines[0] == "F1 1.0"
    assert lines[1] == "19"  # the comment in the README says so


def _resolves(dotted: str) -> bool:
    """Whether `hexgait.a.b.c` names a module, or an attribute of the longest importable
    module prefix."""
    import importlib

    parts = dotted.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for name in parts[k:]:
            if not hasattr(obj, name):
                return False
            obj = getattr(obj, name)
        return True
    return False


def test_every_module_the_docs_name_exists():
    root = README.parent
    docs = [README, root / "models" / "README.md", *sorted((root / "docs").glob("*.md"))]
    named = {(doc.name, m) for doc in docs
             for m in re.findall(r"hexgait(?:\.[A-Za-z_]\w*)+", doc.read_text())}
    assert len(named) > 15
    missing = sorted(f"{doc}: {name}" for doc, name in named if not _resolves(name))
    assert missing == []
    paths = {(doc.name, m) for doc in docs
             for m in re.findall(r"`(hexgait/[\w/]+\.py)`", doc.read_text())}
    assert sorted(f"{d}: {p}" for d, p in paths if not (root / p).is_file()) == []


def test_the_docs_check_catches_a_stale_name():
    assert _resolves("hexgait.gait.memory.GaitMemory")
    assert not _resolves("hexgait.batch.BatchWorld")  # moved to hexgait.sim.world
    assert not _resolves("hexgait.sim.world.NoSuchThing")


def test_scripts_and_benchmarks_name_only_modules_that_exist():
    """Also inside strings (a benchmark's subprocess code), where no import checks them."""
    root = README.parent
    files = [*sorted((root / "scripts").glob("*.py")), *sorted((root / "benchmarks").glob("*.py")),
             root / "firmware" / "harness" / "emulator.py"]
    missing = []
    for path in files:
        text = path.read_text()
        for package, names in re.findall(r"from (hexgait(?:\.\w+)*) import ([\w, ]+)", text):
            for name in (n.strip().split(" as ")[0] for n in names.split(",")):
                if name and not _resolves(f"{package}.{name}"):
                    missing.append(f"{path.name}: {package}.{name}")
        missing += [f"{path.name}: {m}" for m in re.findall(r"hexgait(?:\.[A-Za-z_]\w*)+", text)
                    if not _resolves(m)]
    assert missing == []
