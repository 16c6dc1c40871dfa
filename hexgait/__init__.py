"""hexgait: Associatron gait control of a six-legged robot (Sakai et al.), in memory,
simulation and on hardware.

For notebooks (docs/seeing.md): `hexgait.load_run(path)`, `hexgait.run_episode(config)`,
`hexgait.load_config(path)`, `hexgait.with_overrides(config, {"dotted.key": value})`,
`hexgait.plots` (figure functions), `hexgait.view_run(path)` (the run in a web page:
docs/viewer.md). They are imported on first
use, so `import hexgait` stays light (no numba, mujoco, matplotlib or pandas)."""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

#: name -> (module, attribute); None: the module itself
_LAZY = {
    "load_run": ("hexgait.study.rundata.data", "load_run"),
    "RunData": ("hexgait.study.rundata.data", "RunData"),
    "run_episode": ("hexgait.study.experiments.simulate", "run_episode"),
    "load_config": ("hexgait.config", "load_config"),
    "default_config": ("hexgait.config", "default_config"),
    "with_overrides": ("hexgait.config", "with_overrides"),
    "plots": ("hexgait.study.views.plots", None),
    "view_run": ("hexgait.study.experiments.episodes", "view_run"),
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module 'hexgait' has no attribute {name!r}")
    from importlib import import_module

    module, attribute = _LAZY[name]
    value = import_module(module)
    return value if attribute is None else getattr(value, attribute)


def __dir__() -> list[str]:
    return sorted(__all__)
