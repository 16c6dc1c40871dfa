"""The config in its parts: the whole `ExperimentConfig` goes only to the entry points that
cut it (a command's run function, `build_controller`, `build_model`, the SimRobot and
BatchWorld constructors, ...); everything below them takes the part it needs (the gait table,
the turning set, the sensor or simulation settings, the obstacles), and the turning gaits are
worked out once per controller (`GaitController.turning`).

The tool: `trace_config` runs a run in process under sys.setprofile and records every hexgait
function called with the config object itself (by identity) among its arguments, and counts
the calls of `hexgait.gait.switching.turning_gaits`. `python tests/test_config_parts.py`
prints what it finds for one short episode, `simulate` and the CLI.

Measured before the parts were cut (4 recalls of the default config): run_episode passed the
config whole to 15 functions in 9 modules (turning_gaits 1x); simulate to 21 functions in 11
modules (turning_gaits 3x: the summary, the figures, the top view); the tripod and CPG
configs' episodes to 17 functions in 8 modules (turning_gaits 2x: the controller, the
summary); `hexgait simulate` to 12 modules (13 with a terrain: sim.terrain's generate and
terrain_seed). After: run_episode 9 functions in 7 modules, simulate 11 in 8, the CLI 9
modules with hexgait.config's own validation, with or without a terrain; turning_gaits
once, by the controller."""

from __future__ import annotations

import sys
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

_TURNING = ("hexgait.gait.switching", "turning_gaits")

#: The entry points that may take the whole config, where its parts are cut, and why.
ENTRY_POINTS: dict[tuple[str, str], str] = {
    ("hexgait.study.experiments.simulate", "simulate"): "the command's run function",
    ("hexgait.study.experiments.simulate", "run_episode"): "one episode of a config",
    ("hexgait.gait.baselines", "build_controller"): "the controller of controller.kind",
    ("hexgait.gait.memory", "GaitMemory.from_config"): "the memory: settings, codec, table",
    ("hexgait.gait.baselines", "TripodController.from_config"): "the tripod baseline",
    ("hexgait.gait.baselines", "CpgController.from_config"): "the CPG baseline",
    ("hexgait.sim.model", "build_model"): "the world's compiled model",
    ("hexgait.sim.model", "build_spec"): "... its MjSpec (build_model, world_xml)",
    ("hexgait.sim.robot", "SimRobot.__init__"): "a simulated robot",
    ("hexgait.sim.robot", "SimRobot.from_config"): "... from the config",
    ("hexgait.sim.world", "BatchWorld.__init__"): "B simulations of the config's world",
    ("hexgait.sim.replay", "timing_check"): "the check of the config's timing arithmetic",
    ("hexgait.runs", "open_run"): "the run folder, whose manifest records the config whole",
    ("hexgait.cli.common", "with_run_options"): "--set and --seed laid over the loaded config",
    # the Gymnasium environment (docs/gym.md): it builds a BatchWorld at every reset
    ("hexgait.env.core", "as_config"): "the env's config from a path, a config or None",
    ("hexgait.env.core", "Episodes.__init__"): "the env's episodes: model, faults, patterns",
    ("hexgait.env.hexapod", "_episodes"): "... made for the single and the vector env",
    ("hexgait.env.hexapod", "HexapodEnv.__init__"): "the single env",
    ("hexgait.env.hexapod", "HexapodVectorEnv.__init__"): "the vector env",
    ("hexgait.env.policies", "ControllerPolicy.__init__"): "the config's controller as a policy",
}
#: Modules whose every function may read the whole config: the config's own validation.
ENTRY_MODULES = frozenset({"hexgait.config"})


@dataclass
class ConfigTrace:
    """Calls that received the config whole, by (module, qualified name), and the calls of
    `turning_gaits`."""

    calls: Counter[tuple[str, str]] = field(default_factory=Counter)
    turning_gaits_calls: int = 0

    @property
    def modules(self) -> set[str]:
        return {module for module, _ in self.calls}

    def outside_entry_points(self) -> list[tuple[str, str]]:
        return sorted(c for c in self.calls
                      if c not in ENTRY_POINTS and c[0] not in ENTRY_MODULES)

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


def short_config(recall_steps: int = 4, controller: str | None = None):
    """The default config (or a shipped controller config) cut to a few recalls."""
    from hexgait.config import default_config, load_config

    config = (default_config() if controller is None else
              load_config(Path(__file__).resolve().parents[1] / "configs" / "controllers"
                          / f"{controller}.yaml"))
    return config.model_copy(update={"simulation": config.simulation.model_copy(
        update={"recall_steps": recall_steps})})


def trace_run_episode(recall_steps: int = 4, controller: str | None = None) -> ConfigTrace:
    """One `hexgait simulate`-equivalent episode in process (no files)."""
    from hexgait.study.experiments.simulate import run_episode

    config = short_config(recall_steps, controller)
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


# -------------------------------------------------------------------------------------------


def test_the_tracer_sees_a_whole_config_call_and_not_a_part():
    from hexgait.config import semantic_problems
    from hexgait.gait.switching import turning_gaits

    config = short_config()
    trace = trace_config(config, lambda: (semantic_problems(config),
                                          turning_gaits(config.gaits, config.layout)))
    assert ("hexgait.config", "semantic_problems") in trace.calls
    assert trace.turning_gaits_calls == 1
    assert not any(name == "turning_gaits" for _, name in trace.calls)  # the parts: not whole


@pytest.mark.parametrize("controller", [None, "tripod", "cpg"])
def test_an_episode_cuts_the_config_at_its_entry_points(controller):
    trace = trace_run_episode(controller=controller)
    assert trace.outside_entry_points() == [], "\n".join(trace.lines())
    assert trace.turning_gaits_calls == 1, "\n".join(trace.lines())  # once, by the controller


def test_simulate_and_its_figures_take_the_parts(tmp_path):
    trace = trace_simulate(tmp_path)
    assert trace.outside_entry_points() == [], "\n".join(trace.lines())
    assert trace.turning_gaits_calls == 1, "\n".join(trace.lines())
    (run,) = tmp_path.iterdir()
    assert {"trajectory.png", "gait.png", "similarity.png"} <= {p.name for p in run.iterdir()}


def test_the_cli_on_a_terrain_cuts_the_config_too(tmp_path):
    cfg = tmp_path / "short.yaml"
    cfg.write_text("simulation: {recall_steps: 3}\nworld: {terrain: {kind: steps}}\n")
    trace = trace_cli(["simulate", str(cfg), "--out", str(tmp_path), "--quiet"])
    assert trace.outside_entry_points() == [], "\n".join(trace.lines())
    assert trace.turning_gaits_calls == 1, "\n".join(trace.lines())


if __name__ == "__main__":
    import tempfile

    print("run_episode:")
    print("\n".join(trace_run_episode().lines()))
    with tempfile.TemporaryDirectory() as tmp:
        print("simulate:")
        print("\n".join(trace_simulate(tmp).lines()))
        short = Path(tmp) / "short.yaml"
        short.write_text("simulation: {recall_steps: 4}\n")
        print("cli simulate:")
        print("\n".join(trace_cli(["simulate", str(short), "--out", tmp, "--quiet"]).lines()))
        short.write_text("simulation: {recall_steps: 4}\nworld: {terrain: {kind: steps}}\n")
        print("cli simulate, terrain steps:")
        print("\n".join(trace_cli(["simulate", str(short), "--out", tmp, "--quiet"]).lines()))


def test_the_gym_env_and_its_policy_cut_the_config_at_their_entry_points():
    pytest.importorskip("gymnasium")
    from hexgait.env import HexapodEnv
    from hexgait.env.policies import ControllerPolicy

    config = short_config()

    def episode() -> None:
        env = HexapodEnv(config)
        obs, info = env.reset(seed=1)
        policy = ControllerPolicy(config)
        policy.reset(info)
        for _ in range(config.simulation.recall_steps):
            obs, *_ = env.step(policy(obs))

    trace = trace_config(config, episode)
    assert trace.outside_entry_points() == []
    assert ("hexgait.sim.world", "BatchWorld.__init__") in trace.calls
    assert trace.turning_gaits_calls == 1  # the policy's controller, once
