"""Where the whole config goes: a profiler over one short closed-loop run that records every
hexgait function called with the `ExperimentConfig` object itself (by identity) among its
arguments, and counts the calls of `hexgait.gait.switching.turning_gaits`.

    python tests/config_trace.py            # prints the modules, functions and counts
"""

from __future__ import annotations

import sys
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

_TURNING = ("hexgait.gait.switching", "turning_gaits")


@dataclass
class ConfigTrace:
    """Calls that received the config whole, by (module, qualified name), and the calls of
    `turning_gaits`."""

    calls: Counter[tuple[str, str]] = field(default_factory=Counter)
    turning_gaits_calls: int = 0

    @property
    def modules(self) -> set[str]:
        return {module for module, _ in self.calls}

    def lines(self) -> list[str]:
        out = [f"whole config passed to {len(self.calls)} functions in "
               f"{len(self.modules)} modules; turning_gaits called {self.turning_gaits_calls}x"]
        for module in sorted(self.modules):
            out.append(f"  {module}")
            out.extend(f"      {name} x{n}" for (m, name), n in sorted(self.calls.items())
                       if m == module)
        return out


def _arguments(frame) -> list[Any]:
    """The values of a frame's parameters, the contents of *args and **kwargs included."""
    code = frame.f_code
    n = code.co_argcount + code.co_kwonlyargcount
    names = code.co_varnames[:n]
    star = code.co_varnames[n] if code.co_flags & 0x04 else None
    n += star is not None
    stars = code.co_varnames[n] if code.co_flags & 0x08 else None
    local = frame.f_locals
    values = [local[name] for name in names if name in local]
    if star is not None:
        values.extend(local.get(star, ()))
    if stars is not None:
        values.extend(local.get(stars, {}).values())
    return values


def trace_config(config: Any, fn: Callable[[], Any]) -> ConfigTrace:
    """Run `fn()` under sys.setprofile and record where `config` goes whole (None: any
    `ExperimentConfig`, for a run whose config is made inside `fn`)."""
    from hexgait.config import ExperimentConfig

    trace = ConfigTrace()
    target = id(config)

    def whole(value: Any) -> bool:
        return isinstance(value, ExperimentConfig) if config is None else id(value) == target

    def profile(frame, event, arg):
        if event != "call":
            return
        module = frame.f_globals.get("__name__", "")
        if not module.startswith("hexgait"):
            return
        name = frame.f_code.co_qualname
        if (module, name) == _TURNING:
            trace.turning_gaits_calls += 1
        if any(whole(v) for v in _arguments(frame)):
            trace.calls[(module, name)] += 1

    previous = sys.getprofile()
    sys.setprofile(profile)
    try:
        fn()
    finally:
        sys.setprofile(previous)
    return trace


def short_config(recall_steps: int = 4):
    from hexgait.config import default_config

    config = default_config()
    return config.model_copy(update={"simulation": config.simulation.model_copy(
        update={"recall_steps": recall_steps})})


def trace_run_episode(recall_steps: int = 4) -> ConfigTrace:
    """One `hexgait simulate`-equivalent episode in process (no files)."""
    from hexgait.study.experiments.simulate import run_episode

    config = short_config(recall_steps)
    return trace_config(config, lambda: run_episode(config))


def trace_simulate(out_dir: str | Path, recall_steps: int = 4) -> ConfigTrace:
    """`hexgait simulate --quiet` in process: the episode, its run folder and figures."""
    from hexgait.study.experiments.simulate import simulate

    config = short_config(recall_steps)
    return trace_config(config, lambda: simulate(config, out_dir, echo=lambda _: None))


def trace_cli(args: list[str]) -> ConfigTrace:
    """A `hexgait` command line in process, any config object counted."""
    from typer.testing import CliRunner

    from hexgait.cli import app

    return trace_config(None, lambda: CliRunner().invoke(app, args, catch_exceptions=False))


if __name__ == "__main__":
    import tempfile

    print("run_episode:")
    print("\n".join(trace_run_episode().lines()))
    with tempfile.TemporaryDirectory() as tmp:
        print("simulate:")
        print("\n".join(trace_simulate(tmp).lines()))
        cfg = Path(tmp) / "short.yaml"
        cfg.write_text("simulation: {recall_steps: 4}\n")
        print("cli simulate:")
        print("\n".join(trace_cli(["simulate", str(cfg), "--out", tmp, "--quiet"]).lines()))
        cfg.write_text("simulation: {recall_steps: 4}\nworld: {terrain: {kind: steps}}\n")
        print("cli simulate, terrain steps:")
        print("\n".join(trace_cli(["simulate", str(cfg), "--out", tmp, "--quiet"]).lines()))
