import os
import sys
from pathlib import Path

import pytest

from hexgait.config import default_config
from hexgait.gait.memory import GaitMemory


@pytest.fixture(scope="session")
def config():
    return default_config()


@pytest.fixture(scope="session")
def memory(config):
    return GaitMemory.from_config(config)


@pytest.fixture(scope="session")
def build(tmp_path_factory):
    """The firmware ELF and the simavr harness, built once for the emulated-board tests; they
    skip where the AVR toolchain is missing, and fail instead in CI
    (HEXGAIT_REQUIRE_FIRMWARE=1)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "firmware" / "harness"))
    import emulator as em

    missing = em.missing_tools()
    if missing and os.environ.get("HEXGAIT_REQUIRE_FIRMWARE") == "1":
        pytest.fail("HEXGAIT_REQUIRE_FIRMWARE=1 but missing: " + " ".join(missing))
    if missing:
        pytest.skip("the AVR toolchain / simavr is not installed (apt-get install "
                    + " ".join(missing) + "); .ci/run installs them")
    out = tmp_path_factory.mktemp("firmware-build")
    em.build(out, "firmware", "harness")
    return out


def pytest_collection_modifyitems(config, items):
    """The suite runs on every core (pytest-xdist, the README's `-n auto --dist loadgroup`).
    A module-scoped fixture is made once in each worker that runs a test using it, and again
    whenever that worker comes back to the module after another one; so the tests that use a
    module-scoped fixture of their module form one xdist group, run together on one worker,
    and the fixture (a run folder of every command, a Dask cluster, a browser) is made once,
    as in a run on one process. Tests of the module that use no such fixture stay free to run
    on any worker. Without xdist the marks do nothing."""
    for item in items:
        fixtures = getattr(item, "_fixtureinfo", None)
        if fixtures is None:
            continue
        if any(defs and defs[-1].scope == "module"
               for defs in fixtures.name2fixturedefs.values()):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
