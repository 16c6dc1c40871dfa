"""Experiment configs: YAML files laid over the embedded default, loaded into frozen, typed
objects. Every problem in a file is reported at once, each naming the file, the dotted key,
the bad value and what is allowed (`ConfigError.problems`)."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from hexgait.names import JOINT_KINDS, LEGS, LegName, LegState, leg_state_signs

DEFAULT_SOURCE = "<embedded default>"


class ConfigError(Exception):
    """A config that cannot be used; `problems` holds one line per problem."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("\n".join(problems))


class FrozenModel(BaseModel):
    """The base of every config model: immutable, and unknown keys are errors."""
    model_config = ConfigDict(frozen=True, extra="forbid", strict=False)


Sign = Literal[1, -1]
Pair = tuple[float, float]


class MemoryConfig(FrozenModel):
    learning: Literal["orthogonal", "correlation"] = "orthogonal"
    zero_diagonal: bool = False
    tolerance: Annotated[float, Field(ge=0.0, le=0.5)] = 1e-9
    max_recall_steps: Annotated[int, Field(ge=1, le=1000)] = 20


class AngleTable(FrozenModel):
    lift_up_deg: Annotated[float, Field(ge=-90, le=90)]
    lift_down_deg: Annotated[float, Field(ge=-90, le=90)]
    swing_front_deg: Annotated[float, Field(ge=-90, le=90)]
    swing_back_deg: Annotated[float, Field(ge=-90, le=90)]
    deadband_deg: Annotated[float, Field(ge=0, le=45)]


class VariableConfig(FrozenModel):
    joint: Literal["lift", "swing"]
    legs: dict[LegName, Sign]


class SegmentConfig(FrozenModel):
    name: Annotated[str, Field(min_length=1, pattern=r"^[a-z][a-z0-9_]*$")]
    kind: Literal["angles", "touch", "distance"]
    time: Literal["current", "next"] = "current"
    thresholds_m: tuple[Annotated[float, Field(gt=0.0, le=10.0)], ...] | None = None


class LayoutConfig(FrozenModel):
    angles: AngleTable
    variables: dict[Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$")], VariableConfig]
    angle_code: tuple[tuple[str, ...], ...]
    segments: tuple[SegmentConfig, ...]


class GaitConfig(FrozenModel):
    name: Annotated[str, Field(min_length=1)]
    patterns: tuple[Annotated[str, Field(min_length=1)], ...]
    distance_m: Annotated[float, Field(gt=0.0, le=10.0)]
    legs: dict[LegName, tuple[LegState, ...]]


Extent = Annotated[float, Field(gt=0.0, le=100.0)]


class ObstacleConfig(FrozenModel):
    center: Pair
    size: tuple[Extent, Extent]
    yaw_deg: Annotated[float, Field(ge=-360, le=360)] = 0.0


class WorldConfig(FrozenModel):
    obstacles: tuple[ObstacleConfig, ...] = ()


class StartConfig(FrozenModel):
    position: Pair = (0.0, 0.0)
    heading_deg: Annotated[float, Field(ge=-360, le=360)] = 180.0
    #: "home" (the model's keyframe) or the name of a stored pattern whose current pose the
    #: robot starts in.
    pose: Annotated[str, Field(min_length=1)] = "home"


class TouchSensorConfig(FrozenModel):
    on_n: Annotated[float, Field(gt=0.0, le=100.0)] = 0.5
    off_n: Annotated[float, Field(ge=0.0, le=100.0)] = 0.2


class DistanceSensorConfig(FrozenModel):
    noise_v: Annotated[float, Field(ge=0.0, le=1.0)] = 0.02
    period_s: Annotated[float, Field(gt=0.0, le=1.0)] = 0.038
    window_m: tuple[Annotated[float, Field(gt=0.0, le=5.0)],
                    Annotated[float, Field(gt=0.0, le=5.0)]] = (0.10, 0.80)
    hold_s: Annotated[float, Field(ge=0.0, le=60.0)] = 0.0


class TouchFaultConfig(FrozenModel):
    reversed: Annotated[int, Field(ge=0, le=6)] = 0
    interval_steps: Annotated[int, Field(ge=1, le=10000)] = 1
    legs: tuple[LegName, ...] | None = None


class SensorsConfig(FrozenModel):
    touch: TouchSensorConfig = TouchSensorConfig()
    distance: DistanceSensorConfig = DistanceSensorConfig()
    touch_faults: TouchFaultConfig = TouchFaultConfig()


class SimulationConfig(FrozenModel):
    recall_steps: Annotated[int, Field(ge=1, le=100000)] = 120
    phase_s: Annotated[float, Field(gt=0.0, le=10.0)] = 0.3
    timestep_s: Annotated[float, Field(gt=0.0, le=0.01)] = 0.002
    control_substeps: Annotated[int, Field(ge=1, le=100)] = 5
    servo_speed_deg_s: Annotated[float, Field(gt=0.0, le=5000.0)] = 428.0
    settle_s: Annotated[float, Field(ge=0.0, le=10.0)] = 0.5
    fall_tilt_deg: Annotated[float, Field(gt=0.0, le=180.0)] = 45.0
    obstacle_height_m: Annotated[float, Field(gt=0.0, le=10.0)] = 0.4
    path_every_s: Annotated[float, Field(gt=0.0, le=10.0)] = 0.02


class RecallExperimentConfig(FrozenModel):
    """Paper E1 (section 4.1, Fig. 5): recall from many random initial poses."""

    poses: Annotated[int, Field(ge=1, le=100000)] = 100
    steps: Annotated[int, Field(ge=1, le=100000)] = 30
    within_steps: Annotated[int, Field(ge=1, le=100000)] = 10
    drop_m: Annotated[float, Field(ge=0.0, le=1.0)] = 0.05
    #: The paper's section 4.1 has no obstacle (it is set in 4.2); with one, the walk meets
    #: the obstacle and the switch's "incomplete" recalls (docs/patterns.md) enter the curve.
    with_obstacles: bool = False


class SweepExperimentConfig(FrozenModel):
    """Paper E3 and E4 (section 4.3, Figs. 7 and 8): reversed touch sensors."""

    counts: tuple[Annotated[int, Field(ge=0, le=6)], ...] = (0, 1, 2, 3, 4, 5, 6)
    intervals: tuple[Annotated[int, Field(ge=1, le=10000)], ...] = (1, 2, 3, 5, 10, 20)
    interval_count: Annotated[int, Field(ge=1, le=6)] = 2
    seeds: Annotated[int, Field(ge=1, le=10000)] = 10
    #: None: the reversed sensors are drawn at random each time; or fixed legs for every
    #: condition (the first k of this list are reversed).
    fixed_legs: tuple[LegName, ...] | None = None
    min_rank_correlation: Annotated[float, Field(ge=0.0, le=1.0)] = 0.7
    batch_episodes: Annotated[int, Field(ge=1, le=100000)] = 60


class ExperimentsConfig(FrozenModel):
    threads: Annotated[int, Field(ge=0, le=1024)] = 0  # 0: the machine's cores
    recall: RecallExperimentConfig = RecallExperimentConfig()
    sweep: SweepExperimentConfig = SweepExperimentConfig()


class ExperimentConfig(FrozenModel):
    seed: Annotated[int, Field(ge=0, le=2**32 - 1)] = 0
    memory: MemoryConfig
    layout: LayoutConfig
    gaits: tuple[GaitConfig, ...]
    world: WorldConfig
    start: StartConfig
    sensors: SensorsConfig = SensorsConfig()
    simulation: SimulationConfig = SimulationConfig()
    experiments: ExperimentsConfig = ExperimentsConfig()


# ---------------------------------------------------------------------------------------------
# Loading


def default_config_text() -> str:
    """The embedded default config, as YAML text with its comments."""
    return resources.files("hexgait").joinpath("data/default.yaml").read_text(encoding="utf-8")


def _default_mapping() -> dict[str, Any]:
    return yaml.safe_load(default_config_text())


def default_config() -> ExperimentConfig:
    return config_from_mapping(_default_mapping(), DEFAULT_SOURCE)


def _merge(base: Any, override: Any) -> Any:
    """Lay `override` over `base`: mappings merge key by key, anything else replaces."""
    if isinstance(base, Mapping) and isinstance(override, Mapping):
        merged = dict(base)
        for key, value in override.items():
            merged[key] = _merge(base[key], value) if key in base else value
        return merged
    return copy.deepcopy(override)


def read_yaml_mapping(path: str | Path, *, empty: str | None = None) -> dict[str, Any]:
    """A YAML file's top-level mapping, or ConfigError with one line naming the file.
    `empty`: the message for an empty file; None: an empty file is an empty mapping."""
    path = Path(path)
    source = str(path)
    if not path.exists():
        raise ConfigError([f"{source}: no such file"])
    if path.is_dir():
        raise ConfigError([f"{source}: is a folder, expected a YAML file"])
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError([f"{source}: cannot be read as UTF-8 text ({exc})"]) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError([f"{source}: not valid YAML{where}: {problem}"]) from None
    if data is None:
        if empty is not None:
            raise ConfigError([f"{source}: {empty}"])
        return {}
    if not isinstance(data, Mapping):
        raise ConfigError([f"{source}: the top level is a {type(data).__name__}, "
                           "expected a mapping of keys"])
    return dict(data)


def load_config(path: str | Path | None = None) -> ExperimentConfig:
    """Load a config file laid over the embedded default; no path gives the default."""
    if path is None:
        return default_config()
    data = read_yaml_mapping(path, empty="the file is empty; expected a mapping of config "
                                         "keys (start from `hexgait config`)")
    return config_from_mapping(_merge(_default_mapping(), data), str(path))


def config_from_mapping(data: Mapping[str, Any], source: str) -> ExperimentConfig:
    config, problems = validate_model(ExperimentConfig, data, source)
    if problems:
        raise ConfigError(problems)
    problems = [f"{source}: {key}: {message}" for key, message in semantic_problems(config)]
    if problems:
        raise ConfigError(problems)
    return config


def validate_model(model: type[BaseModel], data: Mapping[str, Any], source: str
                   ) -> tuple[Any, list[str]]:
    """(the validated object, []) or (None, one line per problem naming file and key)."""
    try:
        return model.model_validate(data), []
    except ValidationError as exc:
        return None, [_format_error(model, source, err) for err in exc.errors()]


def _dotted(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "<top level>"


def _model_at(root: type[BaseModel], loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """The pydantic model that holds the last key of `loc` (for listing allowed keys)."""
    model: Any = root
    for part in loc[:-1]:
        if isinstance(part, int) or not hasattr(model, "model_fields"):
            continue
        field = model.model_fields.get(part)
        if field is None:
            continue  # a key of a mapping (servos.L1_swing): the model stays
        model = _inner_model(field.annotation)
        if model is None:
            return None
    return model if hasattr(model, "model_fields") else None


def _inner_model(annotation: Any) -> Any:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in getattr(annotation, "__args__", ()) or ():
        found = _inner_model(arg)
        if found is not None:
            return found
    return None


def _format_error(root: type[BaseModel], source: str, err: Mapping[str, Any]) -> str:
    loc = tuple(err.get("loc", ()))
    key = _dotted(loc)
    kind = err.get("type", "")
    value = err.get("input")
    if kind == "extra_forbidden":
        model = _model_at(root, loc)
        allowed = ", ".join(model.model_fields) if model else "see `hexgait config`"
        return f"{source}: {key}: unknown key; allowed keys here: {allowed}"
    if kind == "missing":
        return f"{source}: {key}: required key is missing"
    message = err.get("msg", "invalid value")
    shown = repr(value)
    if len(shown) > 60:
        shown = shown[:57] + "..."
    return f"{source}: {key}: {message} (got {shown})"


# ---------------------------------------------------------------------------------------------
# Checks that span several keys


def semantic_problems(config: ExperimentConfig) -> list[tuple[str, str]]:
    """(dotted key, message) for every cross-key inconsistency; empty when the config is usable."""
    problems: list[tuple[str, str]] = []
    layout = config.layout
    angles = layout.angles
    if angles.lift_up_deg <= angles.lift_down_deg + 2 * angles.deadband_deg:
        problems.append(("layout.angles.lift_up_deg",
                         f"must exceed lift_down_deg + 2 * deadband_deg "
                         f"= {angles.lift_down_deg + 2 * angles.deadband_deg:g}, "
                         f"got {angles.lift_up_deg:g}"))
    if angles.swing_front_deg <= angles.swing_back_deg + 2 * angles.deadband_deg:
        problems.append(("layout.angles.swing_front_deg",
                         f"must exceed swing_back_deg + 2 * deadband_deg "
                         f"= {angles.swing_back_deg + 2 * angles.deadband_deg:g}, "
                         f"got {angles.swing_front_deg:g}"))

    # Every joint is carried by exactly one variable, so the code decodes to all 12 angles.
    owner: dict[tuple[str, str], str] = {}
    for name, var in layout.variables.items():
        if not var.legs:
            problems.append((f"layout.variables.{name}.legs", "needs at least one leg"))
        for leg in var.legs:
            if (leg, var.joint) in owner:
                problems.append((f"layout.variables.{name}.legs.{leg}",
                                 f"{leg} {var.joint} is already carried by variable "
                                 f"{owner[(leg, var.joint)]!r}; each joint needs exactly one"))
            owner[(leg, var.joint)] = name
    for leg in LEGS:
        for kind in JOINT_KINDS:
            if (leg, kind) not in owner:
                problems.append(("layout.variables",
                                 f"no variable carries {leg} {kind}; every one of the 12 joints "
                                 "needs exactly one"))
    singles = {terms[0] for terms in layout.angle_code if len(terms) == 1}
    if not layout.angle_code:
        problems.append(("layout.angle_code", "needs at least one element"))
    for i, terms in enumerate(layout.angle_code):
        if not terms:
            problems.append((f"layout.angle_code[{i}]", "an element needs at least one variable"))
        if len(set(terms)) != len(terms):
            problems.append((f"layout.angle_code[{i}]", f"repeats a variable: {list(terms)}"))
        for term in terms:
            if term not in layout.variables:
                problems.append((f"layout.angle_code[{i}]",
                                 f"unknown variable {term!r}; allowed: "
                                 f"{', '.join(layout.variables)}"))
    for name in layout.variables:
        if name not in singles:
            problems.append(("layout.angle_code",
                             f"variable {name!r} has no element of its own ([{name}]), so the "
                             "code could not be decoded back to angles"))

    names = [s.name for s in layout.segments]
    for i, seg in enumerate(layout.segments):
        if names.count(seg.name) > 1 and names.index(seg.name) == i:
            problems.append((f"layout.segments[{i}].name", f"{seg.name!r} is used twice"))
        if seg.kind == "distance":
            if not seg.thresholds_m:
                problems.append((f"layout.segments[{i}].thresholds_m",
                                 "a distance segment needs at least one threshold (m)"))
        elif seg.thresholds_m is not None:
            problems.append((f"layout.segments[{i}].thresholds_m",
                             f"only a distance segment takes thresholds, not {seg.kind}"))
        if seg.kind != "angles" and seg.time != "current":
            problems.append((f"layout.segments[{i}].time",
                             f"only angles can be the next state, not {seg.kind}"))
    kinds = [(s.kind, s.time) for s in layout.segments]
    for need in (("angles", "current"), ("touch", "current"), ("distance", "current"),
                 ("angles", "next")):
        count = kinds.count(need)
        if count != 1:
            label = f"{need[1]} {need[0]}" if need[0] == "angles" else need[0]
            problems.append(("layout.segments",
                             f"needs exactly one {label} segment, found {count}"))
    if ("angles", "next") in kinds and any(
        k != ("angles", "next") for k in kinds[kinds.index(("angles", "next")) + 1:]
    ):
        problems.append(("layout.segments", "the next-angles segment must come last"))

    touch = config.sensors.touch
    if touch.off_n >= touch.on_n:
        problems.append(("sensors.touch.off_n",
                         f"must be below on_n = {touch.on_n:g} (hysteresis), got {touch.off_n:g}"))
    near, far = config.sensors.distance.window_m
    if near >= far:
        problems.append(("sensors.distance.window_m",
                         f"the near limit must be below the far one, got [{near:g}, {far:g}]"))
    faults = config.sensors.touch_faults
    if faults.legs is not None and len(faults.legs) != faults.reversed:
        problems.append(("sensors.touch_faults.legs",
                         f"lists {len(faults.legs)} legs for reversed = {faults.reversed}"))
    sim = config.simulation
    chunk = sim.timestep_s * sim.control_substeps
    if sim.phase_s < chunk:
        problems.append(("simulation.phase_s",
                         f"must be at least one control chunk (timestep_s * control_substeps "
                         f"= {chunk:g} s), got {sim.phase_s:g}"))

    sweep = config.experiments.sweep
    if sweep.fixed_legs is not None:
        need = max([*sweep.counts, sweep.interval_count])
        if len(sweep.fixed_legs) < need or len(set(sweep.fixed_legs)) != len(sweep.fixed_legs):
            problems.append(("experiments.sweep.fixed_legs",
                             f"needs at least {need} different legs (the largest count), got "
                             f"{list(sweep.fixed_legs)}"))
    if 0 not in sweep.counts:
        problems.append(("experiments.sweep.counts",
                         "must include 0: the basic motion every deviation is measured against"))

    pattern_names = [name for gait in config.gaits for name in gait.patterns]
    if config.start.pose != "home" and config.start.pose not in pattern_names:
        problems.append(("start.pose", f"must be 'home' or a stored pattern "
                                       f"({', '.join(pattern_names)}), got {config.start.pose!r}"))

    seen: dict[str, str] = {}
    if not config.gaits:
        problems.append(("gaits", "needs at least one gait"))
    for g, gait in enumerate(config.gaits):
        n = len(gait.patterns)
        if n < 2:
            problems.append((f"gaits[{g}].patterns", "a gait needs at least 2 phases"))
        for name in gait.patterns:
            if name in seen:
                problems.append((f"gaits[{g}].patterns",
                                 f"pattern name {name!r} is already used in gait {seen[name]!r}"))
            seen[name] = gait.name
        missing = [leg for leg in LEGS if leg not in gait.legs]
        if missing:
            problems.append((f"gaits[{g}].legs", f"missing legs {missing}; all of {list(LEGS)} "
                                                 "need a phase table"))
        for leg, states in gait.legs.items():
            if len(states) != n:
                problems.append((f"gaits[{g}].legs.{leg}",
                                 f"has {len(states)} phases, the gait has {n} patterns"))
        for k in range(n):
            down = [leg for leg, states in gait.legs.items()
                    if len(states) == n and leg_state_signs(states[k])[0] < 0]
            if len(down) < 3:
                problems.append((f"gaits[{g}].legs",
                                 f"phase {k + 1} ({gait.patterns[k]}) has only {len(down)} legs "
                                 "on the ground; a static gait needs at least 3"))
    return problems


def config_to_yaml(config: ExperimentConfig) -> str:
    """The resolved config as plain YAML (no comments): what a run manifest records."""
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)
