"""Experiment configs: YAML files laid over the embedded default, loaded into frozen, typed
objects. Every problem in a file is reported at once, each naming the file, the dotted key,
the bad value and what is allowed (`ConfigError.problems`). Reading is bounded whatever a
file holds (`hexgait.reading`); every number of a config is finite and inside its range
(docs/config.md)."""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import (
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    Strict,
    StrictBool,
    model_validator,
)

from hexgait.names import JOINT_KINDS, LEGS, LegName, LegState, leg_state_signs
from hexgait.reading import (
    ConfigError,
    bounded_problems,
    parse_yaml,
    read_yaml_mapping,
    validate_model,
)

DEFAULT_SOURCE = "<embedded default>"

class FrozenModel(BaseModel):
    """The base of every config model: immutable, unknown keys are errors, and no number may
    be NaN or infinite."""
    model_config = ConfigDict(frozen=True, extra="forbid", strict=False, allow_inf_nan=False)


def _one_of_signs(value: Any) -> Any:
    # Literal[1, -1] alone takes True and 1.0 for 1.
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError("expected the integer 1 or -1")
    return value


#: Every float of a config: finite; ints are accepted, bools and strings are not.
Float = Annotated[float, Strict(), AllowInfNan(False)]
#: Every integer of a config: bools (`true` is not 1), floats and strings are refused.
Int = Annotated[int, Strict()]


#: The longest name (variable, segment, gait, pattern) a config may use.
MAX_NAME = 64
Name = Annotated[str, Field(min_length=1, max_length=MAX_NAME)]
Identifier = Annotated[str, Field(min_length=1, max_length=MAX_NAME, pattern=r"^[a-z][a-z0-9_]*$")]
Sign = Annotated[Literal[1, -1], BeforeValidator(_one_of_signs)]
#: The touch of the six feet (`names.LEGS` order), "1" touching: "110011".
TouchBits = Annotated[str, Field(min_length=6, max_length=6, pattern=r"^[01]{6}$")]
Flag = StrictBool
#: Positions in the world, m: the arena is at most 200 m across.
Coordinate = Annotated[Float, Field(ge=-100.0, le=100.0)]
Pair = tuple[Coordinate, Coordinate]
Angle = Annotated[Float, Field(ge=-90.0, le=90.0)]
Heading = Annotated[Float, Field(ge=-360.0, le=360.0)]
Extent = Annotated[Float, Field(gt=0.0, le=100.0)]


class MemoryConfig(FrozenModel):
    #: The learning rule: the orthogonal method (the paper's) or correlation learning
    #: (docs/associatron.md).
    learning: Literal["orthogonal", "correlation"] = "orthogonal"
    #: Set the memory matrix's diagonal to 0 after learning.
    zero_diagonal: Flag = False
    #: Singular values below this (relative) count as zero in the orthogonal method.
    tolerance: Annotated[Float, Field(ge=0.0, le=0.5)] = 1e-9
    #: The most iterations of one recall (1: one-step recall).
    max_recall_steps: Annotated[Int, Field(ge=1, le=1000)] = 20
    # iterated: x <- phi(M x) from the cue (the paper's); clamped: the sensed (known) elements
    # are held at their cue values after every update; nearest: not an Associatron but the
    # ideal associative memory, the stored pattern whose cue is nearest (for comparisons)
    recall: Literal["iterated", "clamped", "nearest"] = "iterated"


class AngleTable(FrozenModel):
    #: The lift angle of a lifted leg (states U*).
    lift_up_deg: Angle
    #: The lift angle of a leg on the ground (states D*).
    lift_down_deg: Angle
    #: The swing angle of a leg forward (states *F).
    swing_front_deg: Angle
    #: The swing angle of a leg back (states *B).
    swing_back_deg: Angle
    #: Half the band around each joint's midpoint read as 0 when an angle is encoded.
    deadband_deg: Annotated[Float, Field(ge=0.0, le=45.0)]
    #: A third lift level for gait states HF, HB (high stepping); null: none. Variables of
    #: joint `lift_high` read a lift above the midpoint of lift_up_deg and this as +1.
    lift_high_deg: Angle | None = None


class VariableConfig(FrozenModel):
    #: lift_high: the lift joints again, read against the midpoint of lift_up_deg and
    #: lift_high_deg (+1: lifted high), so a code can tell a high step from a normal one
    joint: Literal["lift", "swing", "lift_high"]
    #: The legs whose joint it carries, each with its sign (1 or -1): the variable reads
    #: the joint's side of its midpoint times the sign.
    legs: dict[LegName, Sign]


class SegmentConfig(FrozenModel):
    #: The segment's name (unique).
    name: Identifier
    #: What it encodes: joint angles, touch, distance, mismatch (touch against the commanded lift,
    #: docs/rough.md) or side (the turn's side, docs/irregular_turn.md).
    kind: Literal["angles", "touch", "distance", "mismatch", "side"]
    #: Angles only: the current pose or the next one (the part the memory completes).
    time: Literal["current", "next"] = "current"
    #: Distance only, needed there: the distance code's thresholds, each element -1 nearer than its
    #: threshold, else +1.
    thresholds_m: Annotated[tuple[Annotated[Float, Field(gt=0.0, le=10.0)], ...],
                            Field(max_length=64)] | None = None
    #: Touch only. null: one element a foot (+1 touching). A list: one element per group, the
    #: signed majority of its feet (+1 touching, -1 not, times the leg's sign; 0 on a tie),
    #: e.g. one tripod vote [{L1: 1, R2: 1, L3: 1, R1: -1, L2: -1, R3: -1}].
    groups: Annotated[tuple[dict[LegName, Sign], ...], Field(min_length=1, max_length=64)
                      ] | None = None
    #: Mismatch only (touch against the commanded lift, docs/rough.md): element i is +1 when
    #: at least at_least[i] feet mismatch, else -1. Which mismatches count: `feet`.
    at_least: Annotated[tuple[Annotated[Int, Field(ge=1, le=6)], ...],
                        Field(min_length=1, max_length=64)] | None = None
    #: lifted: a foot whose lift reads up but touches; lowered: a foot whose lift reads down
    #: but does not touch; both. Mismatch only; null there means lifted.
    feet: Literal["lifted", "lowered", "both"] | None = None
    #: Side only, needed there: how many elements carry the turn's side, the side (+1 left,
    #: -1 right, 0 no turn) times each of the first `elements` current angle-code elements.
    #: The codec leaves them 0; the turn stage (`sensing.turn`) writes the side it chose, and
    #: each gait stores its own (`gaits[].side`).
    elements: Annotated[Int, Field(ge=1, le=64)] | None = None


class LayoutConfig(FrozenModel):
    angles: AngleTable
    #: At most 12: each variable carries at least one of the 12 joints, each joint one variable.
    variables: Annotated[dict[Identifier, VariableConfig], Field(max_length=12)]
    #: The angle code's elements, each the product of the signs of its variables (docs/patterns.md).
    angle_code: Annotated[tuple[Annotated[tuple[Identifier, ...], Field(max_length=12)], ...],
                          Field(max_length=64)]
    #: The pattern's segments in order: exactly one each of current angles, touch, distance and next
    #: angles (last); at most one mismatch and one side.
    segments: Annotated[tuple[SegmentConfig, ...], Field(max_length=16)]


class GaitConfig(FrozenModel):
    #: The gait's name (turn_left, forward ...).
    name: Name
    #: The name of each phase's stored pattern (unique across gaits).
    patterns: Annotated[tuple[Name, ...], Field(max_length=32)]
    #: The distance stored with the gait's patterns: a turning gait below the distance code's
    #: largest threshold, a walking gait above.
    distance_m: Annotated[Float, Field(gt=0.0, le=10.0)]
    #: Per leg L1..R3, its state in each phase: UF, UB, DF, DB (up or down, front or back); HF, HB
    #: lifted to layout.angles.lift_high_deg.
    legs: dict[LegName, Annotated[tuple[LegState, ...], Field(max_length=32)]]
    #: Mismatched feet stored with this gait (the mismatch segment's count): 0 on flat
    #: ground; a rough-ground gait stores what the sensors report there (docs/rough.md).
    mismatch_feet: Annotated[Int, Field(ge=0, le=6)] = 0
    #: The side segment's value stored with this gait: +1 a turn to the left, -1 to the
    #: right, 0 neither (walking); nonzero needs a segment of kind side.
    side: Annotated[Int, Field(ge=-1, le=1)] = 0
    #: Per phase, the stored pattern whose current pose is this phase's next pose (any
    #: gait's); None: the next phase, cyclically (a gait table). A learned memory
    #: (`hexgait learn demo`) stores the transitions it saw, which need not be cycles.
    next: Annotated[tuple[Name, ...], Field(max_length=32)] | None = None
    #: Per phase, the touch stored with it, one 0/1 a foot in `names.LEGS` order ("110011");
    #: None: the feet that are down touch (a gait table). A learned memory stores the touch
    #: its demonstration sensed.
    touch: Annotated[tuple[TouchBits, ...], Field(max_length=32)] | None = None


class ObstacleConfig(FrozenModel):
    #: World x and y of the box's centre.
    center: Pair
    #: The box's sides along x and y (its height: simulation.obstacle_height_m).
    size: tuple[Extent, Extent]
    #: The box's rotation about the vertical.
    yaw_deg: Heading = 0.0


#: docs/terrain.md. flat: today's floor plane; heightfield: seeded smooth relief plus bumps;
#: steps: a stair up or down; slope: an incline; blocks: boxes of random height; gapped: a
#: floor with gaps; file: heights from a .npy or grayscale .png.
#: mixed: a course of patches of the others laid along the start heading.
TerrainKind = Literal["flat", "heightfield", "steps", "slope", "blocks", "gapped", "file",
                      "mixed"]
TERRAIN_KINDS: tuple[TerrainKind, ...] = ("flat", "heightfield", "steps", "slope", "blocks",
                                          "gapped", "file", "mixed")
#: The keys each kind reads besides kind, seed, difficulty, center, size_m; any other key left
#: set (not null) is an error, so a misplaced key is never silently ignored.
TERRAIN_KEYS: dict[str, tuple[str, ...]] = {
    "flat": (),
    "heightfield": ("resolution_m", "amplitude_m", "feature_m", "bump_m"),
    "steps": ("heading_deg", "start_m", "rise_m", "run_m", "count", "direction"),
    "slope": ("heading_deg", "slope_deg"),
    "blocks": ("heading_deg", "block_m", "block_height_m"),
    "gapped": ("heading_deg", "start_m", "gap_m", "tile_m", "gap_depth_m"),
    "file": ("path", "elevation_m"),
    "mixed": ("heading_deg", "start_m", "patches"),
}
Length = Annotated[Float, Field(ge=0.0, le=10.0)]
#: The bounds of the terrain sizes that patches and whole terrains share (docs/terrain.md).
Resolution = Annotated[Float, Field(ge=0.002, le=0.1)]  # hfield sample spacing, m
Span = Annotated[Float, Field(gt=0.0, le=10.0)]  # a positive size, m: relief feature, run, depth
StepCount = Annotated[Int, Field(ge=1, le=100)]
Tile = Annotated[Float, Field(ge=0.01, le=10.0)]  # a block's or tile's side, m
#: The most patches of a mixed course.
MAX_PATCHES = 20
#: The kinds a patch of a mixed course may be, and the keys each reads besides kind,
#: length_m and difficulty. A slope would tilt every later patch (the box and hfield
#: patches are level), and a file has its own extent, so neither is a patch.
PATCH_KEYS: dict[str, tuple[str, ...]] = {
    "flat": (),
    "heightfield": ("resolution_m", "amplitude_m", "feature_m", "bump_m"),
    "steps": ("rise_m", "run_m", "count", "direction"),
    "blocks": ("block_m", "block_height_m"),
    "gapped": ("gap_m", "tile_m", "gap_depth_m"),
}


class PatchConfig(FrozenModel):
    """One patch of a mixed course (docs/terrain.md): a kind's ground over length_m along the
    path, at the level the patch before it left. Feature sizes left null follow difficulty
    (null: the course's)."""

    #: The patch's ground: flat, heightfield, steps, blocks or gapped.
    kind: TerrainKind
    #: The patch's length along the path.
    length_m: Annotated[Float, Field(gt=0.0, le=20.0)]
    #: Its feature sizes left null follow this (null: the course's difficulty).
    difficulty: Annotated[Float, Field(ge=0.0, le=1.0)] | None = None
    #: As world.terrain.resolution_m, for this patch.
    resolution_m: Resolution | None = None
    #: As world.terrain.amplitude_m, for this patch.
    amplitude_m: Length | None = None
    #: As world.terrain.feature_m, for this patch.
    feature_m: Span | None = None
    #: As world.terrain.bump_m, for this patch.
    bump_m: Length | None = None
    #: As world.terrain.rise_m, for this patch.
    rise_m: Length | None = None
    #: As world.terrain.run_m, for this patch.
    run_m: Span | None = None
    #: As world.terrain.count, for this patch.
    count: StepCount | None = None
    #: As world.terrain.direction, for this patch.
    direction: Literal["up", "down"] | None = None
    #: As world.terrain.block_m, for this patch.
    block_m: Tile | None = None
    #: As world.terrain.block_height_m, for this patch.
    block_height_m: Length | None = None
    #: As world.terrain.gap_m, for this patch.
    gap_m: Length | None = None
    #: As world.terrain.tile_m, for this patch.
    tile_m: Tile | None = None
    #: As world.terrain.gap_depth_m, for this patch.
    gap_depth_m: Span | None = None


class TerrainConfig(FrozenModel):
    """The ground (docs/terrain.md). Feature sizes left null follow `difficulty`, scaled to the
    robot's leg length; a value given wins."""

    #: The ground (docs/terrain.md); a key of another kind left set is an error.
    kind: TerrainKind = "flat"
    seed: Annotated[Int, Field(ge=0, le=2**32 - 1)] | None = None  # null: from config.seed
    #: Every feature size left null follows it, in leg lengths (docs/terrain.md's table).
    difficulty: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.5
    #: World x and y of the terrain's centre.
    center: Pair = (0.0, 0.0)
    #: The terrain's extent along x and y.
    size_m: tuple[Annotated[Float, Field(gt=0.0, le=40.0)],
                  Annotated[Float, Field(gt=0.0, le=40.0)]] = (4.0, 4.0)
    heading_deg: Heading | None = None  # the features' direction; null: start.heading_deg
    #: steps, gapped, mixed: where the features start ahead of the start (null: 0.3; mixed: 0).
    start_m: Annotated[Float, Field(ge=-20.0, le=20.0)] | None = None
    #: heightfield: the sample spacing (null: the foot radius / 2); at most 4,000,000 samples.
    resolution_m: Resolution | None = None
    #: heightfield: the smooth relief's amplitude.
    amplitude_m: Length | None = None
    #: heightfield: the relief's feature size.
    feature_m: Span | None = None
    #: heightfield: the bumps' height.
    bump_m: Length | None = None
    #: steps: each step's rise.
    rise_m: Length | None = None
    #: steps: each step's run (depth).
    run_m: Span | None = None
    #: steps: how many steps (null: 5).
    count: StepCount | None = None
    #: steps: up or down (null: up).
    direction: Literal["up", "down"] | None = None
    #: slope: the incline.
    slope_deg: Annotated[Float, Field(ge=-45.0, le=45.0)] | None = None
    #: blocks: each block's side; at most 5,000 boxes.
    block_m: Tile | None = None
    #: blocks: the largest block height.
    block_height_m: Length | None = None
    #: gapped: each gap's width.
    gap_m: Length | None = None
    #: gapped: each tile's side between gaps.
    tile_m: Tile | None = None
    #: gapped: how deep the gaps are.
    gap_depth_m: Span | None = None
    #: file: a .npy or grayscale .png height map, 2..4096 samples a side.
    path: Annotated[str, Field(min_length=1, max_length=4096)] | None = None
    #: file: the height of the map's highest value.
    elevation_m: Span | None = None
    #: mixed: the course's patches in order (docs/terrain.md, "Mixed courses").
    patches: Annotated[tuple[PatchConfig, ...], Field(max_length=MAX_PATCHES)] | None = None


#: Places in the path frame of the start (along the start heading, across it to the left),
#: m from the start position.
PathCoordinate = Annotated[Float, Field(ge=-20.0, le=20.0)]
PathPoint = tuple[PathCoordinate, PathCoordinate]
#: The most boxes an obstacle field may draw.
MAX_FIELD_BOXES = 200
#: The most walls of world.walls.
MAX_WALLS = 20
Thickness = Annotated[Float, Field(gt=0.0, le=1.0)]
Radius = Annotated[Float, Field(ge=0.0, le=20.0)]


class ObstacleFieldConfig(FrozenModel):
    """Seeded boxes in a region ahead of the start (docs/terrain.md): each box's centre
    uniform in the region (path frame), each side uniform in size_m, yaw uniform in yaw_deg
    (from the start heading); a box reaching into a clear disc is drawn again."""

    #: How many boxes.
    count: Annotated[Int, Field(ge=1, le=MAX_FIELD_BOXES)] = 10
    seed: Annotated[Int, Field(ge=0, le=2**32 - 1)] | None = None  # null: from config.seed
    #: [low, high] of the boxes' centres along the start heading (path frame).
    along_m: tuple[PathCoordinate, PathCoordinate] = (0.3, 2.0)
    #: [low, high] of the boxes' centres across it (to the left).
    across_m: tuple[PathCoordinate, PathCoordinate] = (-0.5, 0.5)
    #: [low, high] of each box side.
    size_m: tuple[Annotated[Float, Field(gt=0.0, le=5.0)],
                  Annotated[Float, Field(gt=0.0, le=5.0)]] = (0.05, 0.15)
    #: [low, high] of each box's yaw from the start heading.
    yaw_deg: tuple[Heading, Heading] = (-90.0, 90.0)
    #: No box reaches into this disc around the start.
    clear_start_m: Radius = 0.3
    clear_goal_m: Radius | None = None  # null: boxes may stand on the goal


class WallConfig(FrozenModel):
    """A long thin box from from_m to to_m (path frame), with an optional opening of
    opening_m centred at the fraction opening_at of its length."""

    #: One end of the wall in the start's path frame (along, across).
    from_m: PathPoint
    #: The other end.
    to_m: PathPoint
    #: The wall's thickness.
    thickness_m: Thickness = 0.02
    #: The opening's width (0: none).
    opening_m: Annotated[Float, Field(ge=0.0, le=40.0)] = 0.0
    #: Where the opening is centred, as a fraction of the wall's length.
    opening_at: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.5


class CorridorConfig(FrozenModel):
    """Two walls width_m apart (inner faces) along the path, from start_m for length_m, their
    centre line offset_m to the left; optionally turning by bend_deg at bend_at_m."""

    #: The distance between the walls' inner faces.
    width_m: Annotated[Float, Field(gt=0.0, le=10.0)] = 0.5
    #: Where the corridor starts along the path.
    start_m: PathCoordinate = 0.0
    #: Its length along the path.
    length_m: Annotated[Float, Field(gt=0.0, le=40.0)] = 2.0
    #: Its centre line's offset to the left of the path.
    offset_m: PathCoordinate = 0.0
    bend_at_m: Annotated[Float, Field(gt=0.0, le=40.0)] | None = None  # null: straight
    #: The bend's angle (needs bend_at_m).
    bend_deg: Annotated[Float, Field(ge=-90.0, le=90.0)] = 0.0
    #: The walls' thickness.
    thickness_m: Thickness = 0.02


class WorldConfig(FrozenModel):
    #: Boxes on the floor: their centre (world x y, m), size and yaw.
    obstacles: Annotated[tuple[ObstacleConfig, ...], Field(max_length=100)] = ()
    terrain: TerrainConfig = TerrainConfig()
    #: Generated boxes (hexgait.sim.worlds), joining `obstacles` when the model is built.
    obstacle_field: ObstacleFieldConfig | None = None
    #: Long thin boxes in the start's path frame, each optionally with an opening.
    walls: Annotated[tuple[WallConfig, ...], Field(max_length=MAX_WALLS)] = ()
    #: Two walls along the path; null: none.
    corridor: CorridorConfig | None = None


class StartConfig(FrozenModel):
    #: The torso's world x and y at the start.
    position: Pair = (0.0, 0.0)
    #: The start heading (180: towards -x, the default box).
    heading_deg: Heading = 180.0
    #: "home" (the model's keyframe) or the name of a stored pattern whose current pose the
    #: robot starts in.
    pose: Name = "home"


class TouchSensorConfig(FrozenModel):
    #: A foot's switch closes at this normal force.
    on_n: Annotated[Float, Field(gt=0.0, le=100.0)] = 0.5
    #: It opens again below this (hysteresis; below on_n).
    off_n: Annotated[Float, Field(ge=0.0, le=100.0)] = 0.2


class DistanceSensorConfig(FrozenModel):
    #: The sensor's output noise (sd).
    noise_v: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.02
    #: Its measuring period (GP2Y0A21YK: 38 ms).
    period_s: Annotated[Float, Field(ge=0.001, le=1.0)] = 0.038
    #: [near, far]: the range it reads; outside it, nothing (inf).
    window_m: tuple[Annotated[Float, Field(gt=0.0, le=5.0)],
                    Annotated[Float, Field(gt=0.0, le=5.0)]] = (0.10, 0.80)
    #: A near reading is held this long (0: not held).
    hold_s: Annotated[Float, Field(ge=0.0, le=60.0)] = 0.0


#: How a touch fault is timed (docs/experiments.md): `periodic` every n-th recall from a
#: random phase per episode (the paper's literal reading), `random` each recall with
#: probability 1/n, `burst` n faulty recalls then n clean, `stuck` the sensors hold their
#: last reading (the previous recall's) for n recalls, then n free.
FaultModel = Literal["periodic", "random", "burst", "stuck"]
FAULT_MODELS: tuple[FaultModel, ...] = ("periodic", "random", "burst", "stuck")


class TouchFaultConfig(FrozenModel):
    #: How faults are timed (docs/experiments.md).
    model: FaultModel = "periodic"
    reversed: Annotated[Int, Field(ge=0, le=6)] = 0  # how many sensors a fault hits
    interval_steps: Annotated[Int, Field(ge=1, le=10000)] = 1  # the model's n
    #: null: the reversed sensors drawn at random; or these legs (as many as reversed).
    legs: Annotated[tuple[LegName, ...], Field(max_length=6)] | None = None


class DistanceFaultConfig(FrozenModel):
    """Faults of the distance sensor, per recall: a reading lost (reads as nothing, inf) or
    a spurious near reading. Off by default."""

    #: Probability per recall that a reading is lost (reads as nothing).
    dropout_rate: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.0
    #: Probability per recall of a spurious near reading.
    spurious_rate: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.0
    #: The distance a spurious reading reports.
    spurious_m: Annotated[Float, Field(gt=0.0, le=5.0)] = 0.15


class SensorsConfig(FrozenModel):
    touch: TouchSensorConfig = TouchSensorConfig()
    distance: DistanceSensorConfig = DistanceSensorConfig()
    touch_faults: TouchFaultConfig = TouchFaultConfig()
    distance_faults: DistanceFaultConfig = DistanceFaultConfig()


Spread = Annotated[Float, Field(ge=0.0, le=0.5)]


class RandomizationConfig(FrozenModel):
    """What differs between the episodes of an experiment beyond the sensor noise, so that
    seeds stand for independent trials (docs/simulation.md). Standard deviations; a spread
    is relative (a factor exp(spread * z), z standard normal cut at 3). Each quantity draws
    from its own stream of the episode's seed."""

    in_experiments: Flag = True  # recall and sweep-sensor-errors episodes
    in_simulate: Flag = False  # hexgait simulate: the nominal robot unless asked
    #: Sd of the start's x and y.
    start_position_m: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.02
    #: Sd of the start heading.
    start_heading_deg: Annotated[Float, Field(ge=0.0, le=45.0)] = 3.0
    #: Sd of each joint's start angle.
    joint_angle_deg: Annotated[Float, Field(ge=0.0, le=30.0)] = 2.0
    #: Relative spread of each servo's speed.
    servo_speed_spread: Spread = 0.05
    #: Relative spread of each servo's gain.
    servo_gain_spread: Spread = 0.10
    friction_spread: Spread = 0.10  # the feet's sliding friction (it wins over the floor's)
    touch_threshold_spread: Spread = 0.10  # each foot's on and off thresholds together


class SimulationConfig(FrozenModel):
    #: Recalls (control steps) of one episode.
    recall_steps: Annotated[Int, Field(ge=1, le=100000)] = 120
    #: Seconds a recalled pose is held: the control period (with controller.kind cpg:
    #: controller.cpg.control_period_s).
    phase_s: Annotated[Float, Field(ge=0.001, le=10.0)] = 0.3
    #: MuJoCo's physics step.
    timestep_s: Annotated[Float, Field(ge=1e-4, le=0.01)] = 0.002
    #: Physics steps per control chunk.
    control_substeps: Annotated[Int, Field(ge=1, le=100)] = 5
    #: The servos' top speed.
    servo_speed_deg_s: Annotated[Float, Field(ge=1.0, le=5000.0)] = 428.0
    #: Seconds the robot settles in its start pose before the first recall.
    settle_s: Annotated[Float, Field(ge=0.0, le=10.0)] = 0.5
    #: A torso tilted more than this has fallen.
    fall_tilt_deg: Annotated[Float, Field(gt=0.0, le=180.0)] = 45.0
    #: The obstacles' height.
    obstacle_height_m: Annotated[Float, Field(gt=0.0, le=10.0)] = 0.4
    #: The torso path is sampled this often.
    path_every_s: Annotated[Float, Field(ge=0.001, le=10.0)] = 0.02


class RecallExperimentConfig(FrozenModel):
    """Paper E1 (section 4.1, Fig. 5): recall from many random initial poses."""

    #: Random initial poses, an episode each.
    poses: Annotated[Int, Field(ge=1, le=100000)] = 100
    #: Recalls per episode.
    steps: Annotated[Int, Field(ge=1, le=100000)] = 30
    #: The claim: the gait is reached within this many recalls.
    within_steps: Annotated[Int, Field(ge=1, le=100000)] = 10
    #: The height the robot is dropped from into its pose.
    drop_m: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.05
    #: The paper's section 4.1 has no obstacle (it is set in 4.2); with one, the walk meets
    #: the obstacle and the switch's "incomplete" recalls (docs/patterns.md) enter the curve.
    with_obstacles: Flag = False
    #: Poses per lockstep batch (a chunk of the run; a pose's numbers do not depend on it).
    batch_poses: Annotated[Int, Field(ge=1, le=100000)] = 100


class SweepExperimentConfig(FrozenModel):
    """Paper E3 and E4 (section 4.3, Figs. 7 and 8): touch-sensor faults by count and by
    interval, under each fault model."""

    #: The fault models swept side by side.
    fault_models: Annotated[tuple[FaultModel, ...], Field(min_length=1, max_length=4)] = \
        FAULT_MODELS  # swept side by side

    #: E3's counts of reversed sensors; must include 0 (the basic motion).
    counts: Annotated[tuple[Annotated[Int, Field(ge=0, le=6)], ...],
                      Field(max_length=64)] = (0, 1, 2, 3, 4, 5, 6)
    #: E4's intervals (the model's n).
    intervals: Annotated[tuple[Annotated[Int, Field(ge=1, le=10000)], ...],
                         Field(max_length=64)] = (1, 2, 3, 5, 10, 20)
    #: E3's faults hit every n-th recall (the model's n); 1: every recall.
    count_interval: Annotated[Int, Field(ge=1, le=10000)] = 1
    #: E4's count of reversed sensors.
    interval_count: Annotated[Int, Field(ge=1, le=6)] = 2
    #: Randomized episodes per condition.
    seeds: Annotated[Int, Field(ge=1, le=10000)] = 30
    #: None: the reversed sensors are drawn at random each time; or fixed legs for every
    #: condition (the first k of this list are reversed).
    fixed_legs: Annotated[tuple[LegName, ...], Field(max_length=6)] | None = None
    #: The claim: the deviation's Spearman rank correlation with the count at least this.
    min_rank_correlation: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.7
    #: Episodes per lockstep batch (a chunk).
    batch_episodes: Annotated[Int, Field(ge=1, le=1000)] = 60


class GridExperimentConfig(FrozenModel):
    """Grid runs (`hexgait benchmark`, docs/benchmark.md): what counts as an episode's
    success."""

    #: m: an episode succeeds when its torso gets this far along its start heading, without
    #: a fall or a collision, within its time limit (the episode's length)
    goal_m: Annotated[Float, Field(gt=0.0, le=100.0)] = 1.0
    #: The goal region of `reached_goal`: a disc of goal_radius_m around goal_point (world
    #: x y, m; null: the point goal_m ahead of the torso's start along its start heading).
    goal_point: Pair | None = None
    #: The goal region's radius around goal_point.
    goal_radius_m: Annotated[Float, Field(gt=0.0, le=10.0)] = 0.15
    #: With touch faults, run each seed's fault-free twin in the same batch to measure
    #: `deviation_m`; false halves a faulty point's cost (the benchmark compares controllers
    #: seed by seed instead) and leaves deviation_m empty.
    fault_reference: bool = True


class ExperimentsConfig(FrozenModel):
    threads: Annotated[Int, Field(ge=0, le=1024)] = 0  # 0: the machine's cores
    recall: RecallExperimentConfig = RecallExperimentConfig()
    sweep: SweepExperimentConfig = SweepExperimentConfig()
    grid: GridExperimentConfig = GridExperimentConfig()


#: The distance rule of the baselines: turn while the reading is below this (m).
TurnBelow = Annotated[Float, Field(gt=0.0, le=5.0)]


class TripodControllerConfig(FrozenModel):
    """`tripod`: the gait tables' poses in fixed order, one per phase, with the distance rule
    (docs/controllers.md)."""

    turn_below_m: TurnBelow = 0.35  # tuned (docs/controllers.md)


class CpgControllerConfig(FrozenModel):
    """`cpg`: one phase oscillator a leg, coupled into the walking table's rhythm, with
    Walknet-style touch and position reflexes and the distance rule (docs/controllers.md).
    It owns its control period, `control_period_s`: the loop's `simulation.phase_s` follows
    it (`load_config`, `with_overrides`), and a config where they differ is refused."""

    #: s between commands: the loop's phase_s for this controller. Its targets are ramps, so
    #: it needs many commands a stride (docs/controllers.md), not the memory's 0.3 s poses.
    control_period_s: Annotated[Float, Field(ge=0.001, le=10.0)] = 0.05

    # tuned once (scripts/tune_baselines.py, docs/controllers.md), then frozen:
    #: The distance rule: turn while the reading is below this.
    turn_below_m: TurnBelow = 0.35
    period_s: Annotated[Float, Field(ge=0.1, le=10.0)] = 0.45  # one step cycle
    duty: Annotated[Float, Field(ge=0.3, le=0.9)] = 0.5  # stance share of the cycle
    coupling_per_s: Annotated[Float, Field(ge=0.0, le=100.0)] = 8.0  # K
    # chosen by hand, not searched:
    lower_fraction: Annotated[Float, Field(ge=0.05, le=0.45)] = 0.2  # swing spent lowering
    pep_margin_deg: Annotated[Float, Field(ge=0.0, le=45.0)] = 4.0  # position cue
    min_support: Annotated[Int, Field(ge=0, le=5)] = 3  # load cue: other feet on the ground
    search_deg_s: Annotated[Float, Field(ge=0.0, le=1000.0)] = 60.0  # extension speed
    search_limit_deg: Angle = -20.0  # the furthest a searching leg extends
    substeps: Annotated[Int, Field(ge=1, le=100)] = 10  # oscillator steps a control period


class ControllerConfig(FrozenModel):
    """Which controller chooses the next joint targets: the Associatron's memory or one of
    the baselines (docs/controllers.md)."""

    #: associatron (the memory), or a baseline: tripod or cpg (docs/controllers.md); a baseline
    #: needs a walking and a turning gait.
    kind: Literal["associatron", "tripod", "cpg"] = "associatron"
    tripod: TripodControllerConfig = TripodControllerConfig()
    cpg: CpgControllerConfig = CpgControllerConfig()


class TouchTrustConfig(FrozenModel):
    """How the sensing front end trusts the touch switches (docs/irregular.md): a reversed
    switch reads as an inconsistency (against the contact the memory expects, over time,
    across a tripod) rather than as a cue. Off: the cue takes the switches as sensed.

    Each foot's expected contact is its lift joint's sign (down: touching, up: free); a
    foot that reads otherwise disagrees. Rates are exponential averages over a window of
    recalls (weight 1 / window each recall)."""

    #: Switch the touch-trust stage on (docs/irregular_touch.md).
    enabled: Flag = False
    #: window (recalls) of each foot's disagreement rate; a foot whose rate reaches
    #: distrust_above is masked (read as expected) until it falls to trust_below: a switch
    #: reversed for good disagrees in both phases, every cycle
    leg_window: Annotated[Int, Field(ge=1, le=100)] = 8
    #: A foot whose disagreement rate reaches this is masked (at least trust_below).
    distrust_above: Annotated[Float, Field(gt=0.0, le=1.0)] = 0.75
    #: A masked foot is trusted again once its rate falls to this.
    trust_below: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.5
    #: window (recalls) of the disagreements per recall of the trusted feet; above
    #: noise_above the switches are noise (reversals drawn afresh each recall disagree on
    #: about two feet a recall, rough ground on about one) and nothing passes
    noise_window: Annotated[Int, Field(ge=1, le=100)] = 4
    #: Disagreements a recall above which the switches are noise.
    noise_above: Annotated[Float, Field(gt=0.0, le=6.0)] = 1.6
    #: its value at the start of an episode: above noise_above, the switches are trusted
    #: only once they have read consistently for a few recalls
    noise_start: Annotated[Float, Field(ge=0.0, le=6.0)] = 2.0
    #: what the cue says while the switches are noise: `blind`, no mismatch (the walking
    #: gait); `rough`, the mismatch of one foot (the high step: ground unknown, lift high)
    when_noisy: Literal["blind", "rough"] = "blind"
    #: a recall is evidence of ground higher than the step when 1..lifted_max trusted lifted
    #: feet touch while at most stance_free_max trusted standing feet read free
    lifted_max: Annotated[Int, Field(ge=1, le=6)] = 2
    #: At most this many trusted standing feet may read free in a recall of evidence.
    stance_free_max: Annotated[Int, Field(ge=0, le=6)] = 1
    #: a confirmation needs, among its recalls of evidence, one where at least
    #: stance_free_min standing feet other than unloaded_feet read free: on flat ground the
    #: rear standing foot carries no load and reads free half the time (docs/rough.md), so
    #: only another free foot beside the touching lifted one says what one reversed switch
    #: cannot
    stance_free_min: Annotated[Int, Field(ge=0, le=6)] = 0
    #: The feet that may carry no load while standing (not counted by stance_free_min).
    unloaded_feet: Annotated[tuple[LegName, ...], Field(max_length=6)] = ("L3", "R3")
    #: the mismatch passes once confirm_count of the last confirm_window recalls were
    #: evidence (a real contact recurs over swings, a random reversal seldom does) ...
    confirm_window: Annotated[Int, Field(ge=1, le=32)] = 4
    #: Recalls of evidence among the last confirm_window (at most confirm_window).
    confirm_count: Annotated[Int, Field(ge=1, le=32)] = 2
    #: ... and keeps passing (mismatch code of one foot) for hold recalls after the last
    #: confirmed one: the rough gait's hysteresis, which the linear memory lacks
    hold: Annotated[Int, Field(ge=1, le=64)] = 4
    #: a recall where at least strong_count trusted feet disagree confirms alone, noise or
    #: not: with at most two switches reversed, two or more feet then really disagree, and
    #: flat ground shows at most one (the unloaded rear foot); 7: off
    strong_count: Annotated[Int, Field(ge=1, le=7)] = 4

    @model_validator(mode="after")
    def _ordered(self) -> TouchTrustConfig:
        if self.trust_below > self.distrust_above:
            raise ValueError("sensing.touch: trust_below must be <= distrust_above")
        if self.confirm_count > self.confirm_window:
            raise ValueError("sensing.touch: confirm_count must be <= confirm_window")
        return self


class TurnSenseConfig(FrozenModel):
    """How the sensing front end chooses the turn's side and length from the distance
    readings (docs/irregular.md). Off: the gait table's turn, held `sensors.distance.hold_s`.
    On (needs a `side` segment and gaits storing side +1 and -1): a scan per episode
    (`gait.turn_sense.TurnSense`): a near reading starts a turn to one side; if the beam
    is still blocked after `scan_steps` turning recalls the turn flips to the other side;
    once the beam is clear it keeps turning for the recalls that swing the body's half width
    past the nearest point seen, then walks. The stage writes the side and the distance code
    into the cue: the memory recalls the gait."""

    #: Switch the sensed turn on (needs a side segment and gaits of side 1 and -1).
    enabled: Flag = False
    #: A reading nearer than this (m) starts a turn, or keeps the turn from ending.
    near_m: Annotated[Float, Field(gt=0.0, le=5.0)] = 0.30
    #: While turning, a reading nearer than this (m) still blocks the beam; clear is at or
    #: beyond it (0.8: nothing in the PSD's window). A box seen farther along its face as the
    #: turn sweeps along it stays blocking, so the scan flips instead of leaving early.
    clear_m: Annotated[Float, Field(gt=0.0, le=5.0)] = 0.6
    #: The side a first turn tries (later turns: the side that cleared last, `keep_steps`).
    first_side: Literal["left", "right"] = "left"
    #: Turning recalls on the first side before, the beam still blocked, the turn flips
    #: (once a turn: the other side then turns until clear).
    scan_steps: Annotated[Int, Field(ge=1, le=200)] = 6
    #: The turning gait's yaw per turning recall (deg), measured on flat ground; it converts
    #: the angle still to turn after the beam cleared into recalls.
    turn_deg_per_step: Annotated[Float, Field(gt=0.0, le=90.0)] = 7.5
    #: The half width (m) the body must clear past the nearest point seen (legs, margin).
    half_width_m: Annotated[Float, Field(gt=0.0, le=2.0)] = 0.20
    #: Turning recalls after the beam cleared: at least this many, at most max_margin_steps.
    min_margin_steps: Annotated[Int, Field(ge=0, le=200)] = 1
    #: The most turning recalls after the beam cleared (at least min_margin_steps).
    max_margin_steps: Annotated[Int, Field(ge=0, le=200)] = 12
    #: Recalls after a turn in which a new near reading turns to the same side again (the
    #: obstacle is still being passed: no dithering). 0: every turn starts at first_side.
    keep_steps: Annotated[Int, Field(ge=0, le=10000)] = 20
    #: A sweep after this many recalls of walking (0: never): the one beam looks beside the
    #: path, `sweep_steps` turning recalls to the left, twice that to the right, and back.
    sweep_every: Annotated[Int, Field(ge=0, le=10000)] = 0
    #: Turning recalls of a sweep to the left (twice that to the right, and back).
    sweep_steps: Annotated[Int, Field(ge=1, le=50)] = 3
    #: Sweep only if the beam read something (a finite reading, inside its window) in the
    #: last this many recalls: on open ground it then never sweeps. 0: sweep regardless.
    sweep_seen_steps: Annotated[Int, Field(ge=0, le=10000)] = 0


class SensingConfig(FrozenModel):
    """The sensing front end between the sensors and the memory's cue (`gait.sensing`): each
    part is off by default, so the paper's memory reads its sensors directly."""

    touch: TouchTrustConfig = TouchTrustConfig()
    turn: TurnSenseConfig = TurnSenseConfig()


class OnlineLearningConfig(FrozenModel):
    """Learning while walking (`gait.teaching`, docs/online.md): where the sensed cue is less
    similar than `below_similarity` to every stored pattern's, the teacher's command is walked
    instead and [a cue | the teacher's next pose] is added to the memory (Greville's update,
    `gait.online`). Off by default (`teacher: null`)."""

    #: null: no learning while walking; tripod: where the memory does not know the sensed situation,
    #: the tripod's command is walked and a pattern added (docs/online.md). Needs controller.kind
    #: associatron and orthogonal memory.
    teacher: Literal["tripod"] | None = None
    #: The teacher steps in where no stored pattern agrees with this share of the sensed cue's
    #: elements (1.0: where none has the cue exactly).
    below_similarity: Annotated[Float, Field(ge=0.0, le=1.0)] = 1.0
    #: the current part of the pattern added: the teacher's gait-table pattern's (`table`) or
    #: the sensed cue's (`sensed`: the sensed touch makes near-duplicates the recall confuses)
    cue: Literal["table", "sensed"] = "table"
    #: stop adding at this many stored patterns; null: until the memory is full (rank N - 1)
    max_patterns: Annotated[Int, Field(ge=1, le=4096)] | None = None
    #: the gait table's patterns the memory starts with; null: all of them
    start_with: Annotated[tuple[Name, ...], Field(min_length=1, max_length=512)] | None = None
    #: ||x - M x|| <= tolerance * ||x||: the pattern is dependent on the stored ones, refused
    tolerance: Annotated[Float, Field(gt=0.0, le=1e-3)] = 1e-9


class LearningConfig(FrozenModel):
    """Learning beyond the gait table's patterns; `online`: while walking."""

    online: OnlineLearningConfig = OnlineLearningConfig()


class ExperimentConfig(FrozenModel):
    #: The root of every seed a run draws: episode s of an experiment is seeded (seed, s); the
    #: terrain's and obstacle field's follow it while theirs are null. `--seed N` sets it.
    seed: Annotated[Int, Field(ge=0, le=2**32 - 1)] = 0
    memory: MemoryConfig
    layout: LayoutConfig
    #: The gait library: each gait a table of per-leg phases, its patterns stored in the memory.
    gaits: Annotated[tuple[GaitConfig, ...], Field(max_length=16)]
    world: WorldConfig
    start: StartConfig
    sensors: SensorsConfig = SensorsConfig()
    simulation: SimulationConfig = SimulationConfig()
    randomization: RandomizationConfig = RandomizationConfig()
    experiments: ExperimentsConfig = ExperimentsConfig()
    controller: ControllerConfig = ControllerConfig()
    sensing: SensingConfig = SensingConfig()
    learning: LearningConfig = LearningConfig()


def default_config_text() -> str:
    """The embedded default config, as YAML text with its comments."""
    return resources.files("hexgait").joinpath("data/default.yaml").read_text(encoding="utf-8")


def _default_mapping() -> dict[str, Any]:
    return parse_yaml(default_config_text(), DEFAULT_SOURCE)


def default_config() -> ExperimentConfig:
    return config_from_mapping(_default_mapping(), DEFAULT_SOURCE)


def _merge(base: Any, override: Any) -> Any:
    """Lay `override` over `base`: mappings merge key by key, anything else replaces; null
    over a mapping removes it (a default layout variable a layout does not use:
    `layout.variables.tripod_lift: null`)."""
    if isinstance(base, Mapping) and isinstance(override, Mapping):
        merged = dict(base)
        for key, value in override.items():
            if value is None and isinstance(base.get(key), Mapping):
                merged.pop(key)
                continue
            merged[key] = _merge(base[key], value) if key in base else value
        return merged
    return copy.deepcopy(override)


def load_config(path: str | Path | None = None) -> ExperimentConfig:
    """Load a config file laid over the embedded default; no path gives the default."""
    if path is None:
        return default_config()
    data = read_yaml_mapping(path, empty="the file is empty; expected a mapping of config "
                                         "keys (start from `hexgait config`)")
    return overlay_config(data, str(path))


def overlay_config(data: Mapping[str, Any], source: str) -> ExperimentConfig:
    """A mapping of config keys laid over the embedded default, as a file is (`load_config`):
    what a command that writes a config (`hexgait learn`) checks before writing it."""
    default = _default_mapping()
    merged = _merge(default, data)
    _follow_control_period(merged, default, data)
    return config_from_mapping(merged, source)


def _given(tree: Any, dotted: str) -> bool:
    """Whether the user's mapping (a file, or overrides nested by their dotted keys) sets
    `dotted` itself."""
    node = tree
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False
        node = node[part]
    return True


def _get(tree: Any, dotted: str) -> Any:
    node = tree
    for part in dotted.split("."):
        node = node.get(part) if isinstance(node, Mapping) else None
    return node


def _follow_control_period(merged: dict[str, Any], base: Mapping[str, Any],
                           given: Mapping[str, Any]) -> None:
    """A controller owns its control period: when the user's keys (`given`) make the
    controller a CPG over a `base` that was not one, or set the CPG's
    `control_period_s`, without setting `simulation.phase_s` themselves, the loop's phase
    becomes that period, and `simulation.recall_steps` (unless given too) is scaled to keep
    the base's episode length (the default's 120 x 0.3 s = 36 s: 720 x 0.05 s). A base that
    is already a CPG keeps its timing. Edits `merged` in place; bad values are left for
    validation to report."""
    if _get(merged, "controller.kind") != "cpg" or _given(given, "simulation.phase_s"):
        return
    if _get(base, "controller.kind") == "cpg" and not _given(
            given, "controller.cpg.control_period_s"):
        return
    period = _get(merged, "controller.cpg.control_period_s")
    if period is None:  # the default's
        period = CpgControllerConfig().control_period_s
    sim = merged.get("simulation")
    old_phase, old_steps = _get(base, "simulation.phase_s"), _get(base, "simulation.recall_steps")
    if not isinstance(sim, dict) or not _number(period) or not _number(old_phase):
        return
    sim["phase_s"] = period
    if not _given(given, "simulation.recall_steps") and _number(old_steps) and period > 0:
        sim["recall_steps"] = steps_lasting(old_steps * old_phase, period)


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def config_from_mapping(data: Mapping[str, Any], source: str) -> ExperimentConfig:
    """A validated config from plain data (a file laid over the default, a run manifest's
    config), or ConfigError with one line per problem."""
    config, problems = validate_model(ExperimentConfig, data, source)
    if problems:
        raise ConfigError(problems)
    try:
        found = semantic_problems(config)
    except RecursionError:  # pragma: no cover - the models bound every depth
        raise ConfigError([f"{source}: nested too deeply to check"]) from None
    if found:
        raise ConfigError(bounded_problems([f"{source}: {key}: {message}"
                                            for key, message in found], source))
    return config


# ---------------------------------------------------------------------------------------------
# Checks that span several keys

#: The most physics steps one command may run, summed over its episodes: about 45 times the
#: default sensor-error sweep (21 million), hours of computing at most, never unbounded.
MAX_PHYSICS_STEPS = 10**9
#: The most torso path samples one command may record, summed over its episodes.
MAX_PATH_SAMPLES = 2 * 10**7

Problems = list[tuple[str, str]]


def semantic_problems(config: ExperimentConfig) -> Problems:
    """(dotted key, message) for every cross-key inconsistency; empty when the config is usable."""
    return [
        *_angle_problems(config.layout.angles),
        *_variable_problems(config.layout),
        *_angle_code_problems(config.layout),
        *_segment_problems(config.layout.segments),
        *_sensor_problems(config.sensors),
        *_timing_problems(config.simulation),
        *_sweep_problems(config.experiments.sweep),
        *_start_problems(config),
        *_terrain_problems(config.world.terrain),
        *_world_problems(config.world),
        *_gait_problems(config.gaits),
        *_rough_gait_problems(config),
        *_controller_problems(config),
        *_turn_sense_problems(config),
        *_run_size_problems(config),
        *_online_learning_problems(config),
    ]


def _turn_sense_problems(config: ExperimentConfig) -> Problems:
    """The sensed turn writes a side: it needs a side segment and a turning gait stored
    for each side; its margin bounds are ordered."""
    turn = config.sensing.turn
    if not turn.enabled:
        return []
    problems: Problems = []
    if not any(s.kind == "side" for s in config.layout.segments):
        problems.append(("sensing.turn.enabled", "needs a segment of kind side in "
                                                 "layout.segments (the side it chooses)"))
    sides = {g.side for g in config.gaits}
    if not {1, -1} <= sides:
        problems.append(("sensing.turn.enabled",
                         "needs a gait with side 1 (left) and one with side -1 (right); got "
                         f"sides {sorted(sides)}"))
    if turn.clear_m < turn.near_m:
        problems.append(("sensing.turn.clear_m", f"must be at least near_m = {turn.near_m:g}, "
                                                 f"got {turn.clear_m:g}"))
    if turn.min_margin_steps > turn.max_margin_steps:
        problems.append(("sensing.turn.min_margin_steps",
                         f"must be at most max_margin_steps = {turn.max_margin_steps}, got "
                         f"{turn.min_margin_steps}"))
    return problems


def _angle_problems(angles: AngleTable) -> Problems:
    """The dead band must leave room between the two sides of each joint's midpoint."""
    problems: Problems = []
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
    if (angles.lift_high_deg is not None
            and angles.lift_high_deg <= angles.lift_up_deg + 2 * angles.deadband_deg):
        problems.append(("layout.angles.lift_high_deg",
                         f"must exceed lift_up_deg + 2 * deadband_deg "
                         f"= {angles.lift_up_deg + 2 * angles.deadband_deg:g}, "
                         f"got {angles.lift_high_deg:g}"))
    return problems


def _variable_problems(layout: LayoutConfig) -> Problems:
    """Every joint is carried by exactly one variable, so the code decodes to all 12 angles."""
    problems: Problems = []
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
        if var.joint == "lift_high" and layout.angles.lift_high_deg is None:
            problems.append((f"layout.variables.{name}.joint",
                             "lift_high needs layout.angles.lift_high_deg (a number, deg)"))
    for leg in LEGS:
        for kind in JOINT_KINDS:
            if (leg, kind) not in owner:
                problems.append(("layout.variables",
                                 f"no variable carries {leg} {kind}; every one of the 12 joints "
                                 "needs exactly one"))
    return problems


def _angle_code_problems(layout: LayoutConfig) -> Problems:
    """The angle code's elements name known variables, and each variable has its own one."""
    problems: Problems = []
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
    return problems


def _segment_problems(segments: tuple[SegmentConfig, ...]) -> Problems:
    """One segment of each kind, unique names, thresholds only on the distance one, the
    next-angles segment last."""
    problems: Problems = []
    names = [s.name for s in segments]
    for i, seg in enumerate(segments):
        if names.count(seg.name) > 1 and names.index(seg.name) == i:
            problems.append((f"layout.segments[{i}].name", f"{seg.name!r} is used twice"))
        if seg.kind == "distance":
            if not seg.thresholds_m:
                problems.append((f"layout.segments[{i}].thresholds_m",
                                 "a distance segment needs at least one threshold (m)"))
        elif seg.thresholds_m is not None:
            problems.append((f"layout.segments[{i}].thresholds_m",
                             f"only a distance segment takes thresholds, not {seg.kind}"))
        if seg.groups is not None:
            if seg.kind != "touch":
                problems.append((f"layout.segments[{i}].groups",
                                 f"only a touch segment takes groups, not {seg.kind}"))
            for g, group in enumerate(seg.groups):
                if not group:
                    problems.append((f"layout.segments[{i}].groups[{g}]",
                                     "a group needs at least one leg"))
        for key in ("at_least", "feet"):
            if seg.kind == "mismatch" and key == "at_least" and not seg.at_least:
                problems.append((f"layout.segments[{i}].at_least",
                                 "a mismatch segment needs at least one count (1..6 feet)"))
            if seg.kind != "mismatch" and getattr(seg, key) is not None:
                problems.append((f"layout.segments[{i}].{key}",
                                 f"only a mismatch segment takes {key}, not {seg.kind}"))
        if seg.kind != "angles" and seg.time != "current":
            problems.append((f"layout.segments[{i}].time",
                             f"only angles can be the next state, not {seg.kind}"))
    kinds = [(s.kind, s.time) for s in segments]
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
    for i, seg in enumerate(segments):
        if seg.kind == "side" and seg.elements is None:
            problems.append((f"layout.segments[{i}].elements",
                             "a side segment needs elements (1..64)"))
        elif seg.kind != "side" and seg.elements is not None:
            problems.append((f"layout.segments[{i}].elements",
                             f"only a side segment takes elements, not {seg.kind}"))
    if kinds.count(("side", "current")) > 1:
        problems.append(("layout.segments", "takes at most one side segment, found "
                                            f"{kinds.count(('side', 'current'))}"))
    if kinds.count(("mismatch", "current")) > 1:
        problems.append(("layout.segments", "takes at most one mismatch segment, found "
                                            f"{kinds.count(('mismatch', 'current'))}"))
    return problems


def _sensor_problems(sensors: SensorsConfig) -> Problems:
    """Touch hysteresis, the distance window's order, the reversed legs' count."""
    problems: Problems = []
    touch = sensors.touch
    if touch.off_n >= touch.on_n:
        problems.append(("sensors.touch.off_n",
                         f"must be below on_n = {touch.on_n:g} (hysteresis), got {touch.off_n:g}"))
    near, far = sensors.distance.window_m
    if near >= far:
        problems.append(("sensors.distance.window_m",
                         f"the near limit must be below the far one, got [{near:g}, {far:g}]"))
    faults = sensors.touch_faults
    if faults.legs is not None and len(faults.legs) != faults.reversed:
        problems.append(("sensors.touch_faults.legs",
                         f"lists {len(faults.legs)} legs for reversed = {faults.reversed}"))
    return problems


def _timing_problems(sim: SimulationConfig) -> Problems:
    """A phase lasts at least one control chunk."""
    chunk = sim.timestep_s * sim.control_substeps
    if sim.phase_s < chunk:
        return [("simulation.phase_s",
                 f"must be at least one control chunk (timestep_s * control_substeps "
                 f"= {chunk:g} s), got {sim.phase_s:g}")]
    return []


def _sweep_problems(sweep: SweepExperimentConfig) -> Problems:
    """Enough fixed legs for the largest count; the basic motion (count 0) is measured."""
    problems: Problems = []
    if sweep.fixed_legs is not None:
        need = max([*sweep.counts, sweep.interval_count])
        if len(sweep.fixed_legs) < need or len(set(sweep.fixed_legs)) != len(sweep.fixed_legs):
            problems.append(("experiments.sweep.fixed_legs",
                             f"needs at least {need} different legs (the largest count), got "
                             f"{list(sweep.fixed_legs)}"))
    if 0 not in sweep.counts:
        problems.append(("experiments.sweep.counts",
                         "must include 0: the basic motion every deviation is measured against"))
    return problems


def _start_problems(config: ExperimentConfig) -> Problems:
    """The start pose is home or a stored pattern."""
    pattern_names = [name for gait in config.gaits for name in gait.patterns]
    if config.start.pose != "home" and config.start.pose not in pattern_names:
        return [("start.pose", f"must be 'home' or a stored pattern "
                               f"({', '.join(pattern_names)}), got {config.start.pose!r}")]
    return []


def _terrain_problems(terrain: TerrainConfig) -> Problems:
    """Only the kind's own keys are set; a file terrain names its file."""
    problems = _misplaced_keys(terrain, terrain.kind, TERRAIN_KEYS, "world.terrain", "kind")
    if terrain.kind == "file" and terrain.path is None:
        problems.append(("world.terrain.path", "kind file needs the path of a .npy or "
                                               "grayscale .png height map"))
    if terrain.path is not None and not terrain.path.lower().endswith((".npy", ".png")):
        problems.append(("world.terrain.path",
                         f"must end in .npy or .png, got {terrain.path!r}"))
    if terrain.kind == "mixed" and not terrain.patches:
        problems.append(("world.terrain.patches", "kind mixed needs a list of patches, each "
                                                  "a mapping with kind and length_m"))
    for n, patch in enumerate(terrain.patches or ()):
        problems += _patch_problems(f"world.terrain.patches[{n}]", patch)
    return problems


def _patch_problems(key: str, patch: PatchConfig) -> Problems:
    """A patch is one of PATCH_KEYS' kinds and sets only that kind's keys; steps fit in it."""
    if patch.kind not in PATCH_KEYS:
        return [(f"{key}.kind", f"{patch.kind!r} cannot be a patch of a mixed course; allowed: "
                                f"{', '.join(PATCH_KEYS)}")]
    return _misplaced_keys(patch, patch.kind, PATCH_KEYS, key, "a patch of kind")


def _misplaced_keys(section: Any, kind: str, keys_of: Mapping[str, tuple[str, ...]],
                    where: str, what: str) -> Problems:
    """Each key that some other kind reads but this `kind` does not, left set (not null): an
    error, so that a misplaced key is never silently ignored."""
    own = keys_of[kind]
    problems: Problems = []
    for name in dict.fromkeys(k for keys in keys_of.values() for k in keys):
        if name not in own and getattr(section, name) is not None:
            users = [k for k, keys in keys_of.items() if name in keys]
            problems.append((f"{where}.{name}",
                             f"applies to {what} {' or '.join(users)}, not {kind}; {kind} "
                             f"takes: {', '.join(own) or 'no feature keys'}"))
    return problems


def _world_problems(world: WorldConfig) -> Problems:
    """Ranges run from low to high; a wall's opening fits in it; a corridor bends inside it."""
    problems: Problems = []
    field = world.obstacle_field
    if field is not None:
        for name in ("along_m", "across_m", "size_m", "yaw_deg"):
            lo, hi = getattr(field, name)
            if lo > hi:
                problems.append((f"world.obstacle_field.{name}",
                                 f"must be [low, high] with low <= high, got [{lo:g}, {hi:g}]"))
    for n, wall in enumerate(world.walls):
        length = ((wall.to_m[0] - wall.from_m[0]) ** 2 + (wall.to_m[1] - wall.from_m[1]) ** 2
                  ) ** 0.5
        if length == 0:
            problems.append((f"world.walls[{n}].to_m", "must differ from from_m"))
        elif wall.opening_m >= length:
            problems.append((f"world.walls[{n}].opening_m",
                             f"{wall.opening_m:g} m must be shorter than the wall "
                             f"({length:g} m)"))
    corridor = world.corridor
    if corridor is not None:
        if corridor.bend_at_m is not None and corridor.bend_at_m >= corridor.length_m:
            problems.append(("world.corridor.bend_at_m",
                             f"{corridor.bend_at_m:g} m must be inside the corridor "
                             f"(length_m {corridor.length_m:g} m)"))
        if corridor.bend_deg != 0 and corridor.bend_at_m is None:
            problems.append(("world.corridor.bend_deg", "a bend needs bend_at_m (where along "
                                                        "the corridor it turns)"))
    return problems


def _gait_problems(gaits: tuple[GaitConfig, ...]) -> Problems:
    """Each gait: at least 2 phases, unique pattern names, a full phase table per leg, at
    least 3 legs on the ground in every phase."""
    problems: Problems = []
    seen: dict[str, str] = {}
    if not gaits:
        problems.append(("gaits", "needs at least one gait"))
    for g, gait in enumerate(gaits):
        n = len(gait.patterns)
        if n < (2 if gait.next is None else 1):  # a learned gait's next may leave it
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
        for key, per_phase in (("next", gait.next), ("touch", gait.touch)):
            if per_phase is not None and len(per_phase) != n:
                problems.append((f"gaits[{g}].{key}",
                                 f"has {len(per_phase)} entries, the gait has {n} patterns"))
        for k in range(n):
            down = [leg for leg, states in gait.legs.items()
                    if len(states) == n and leg_state_signs(states[k])[0] < 0]
            if len(down) < 3:
                problems.append((f"gaits[{g}].legs",
                                 f"phase {k + 1} ({gait.patterns[k]}) has only {len(down)} legs "
                                 "on the ground; a static gait needs at least 3"))
    for g, gait in enumerate(gaits):
        unknown = [name for name in gait.next or () if name not in seen]
        if unknown:
            problems.append((f"gaits[{g}].next", f"names no stored pattern: {unknown[0]!r} "
                                                 f"(patterns: {', '.join(seen)})"))
    return problems


def _rough_gait_problems(config: ExperimentConfig) -> Problems:
    """High states (HF, HB) need a high lift level and a lift_high variable for the leg, so
    the code can carry them; a stored mismatch count needs a mismatch segment."""
    problems: Problems = []
    layout = config.layout
    high_legs = {leg for var in layout.variables.values() if var.joint == "lift_high"
                 for leg in var.legs}
    has_mismatch = any(s.kind == "mismatch" for s in layout.segments)
    for g, gait in enumerate(config.gaits):
        for leg, states in gait.legs.items():
            if not any(state[0] == "H" for state in states):
                continue
            if layout.angles.lift_high_deg is None:
                problems.append((f"gaits[{g}].legs.{leg}", "states HF, HB need "
                                 "layout.angles.lift_high_deg (a number, deg)"))
            elif leg not in high_legs:
                problems.append((f"gaits[{g}].legs.{leg}", "states HF, HB need a "
                                 f"layout.variables entry of joint lift_high carrying {leg}"))
        if gait.side and not any(s.kind == "side" for s in layout.segments):
            problems.append((f"gaits[{g}].side",
                             f"{gait.side} needs a segment of kind side in layout.segments "
                             "(or 0)"))
        if gait.mismatch_feet and not has_mismatch:
            problems.append((f"gaits[{g}].mismatch_feet",
                             f"{gait.mismatch_feet} needs a segment of kind mismatch in "
                             "layout.segments (or 0)"))
    return problems


def _controller_problems(config: ExperimentConfig) -> Problems:
    """A baseline walks the first walking gait and turns with the first turning gait (stored
    nearer than the distance code's largest threshold, as `gait.switching.turning_gaits`
    says), so it needs one of each; a searching leg extends below the stance angle."""
    kind = config.controller.kind
    if kind == "associatron":
        return []
    problems: Problems = []
    for g, gait in enumerate(config.gaits):
        if gait.next is not None:
            problems.append((f"gaits[{g}].next", f"{kind!r} plays gait tables in phase order; "
                                                 "a learned memory's transitions (next) need "
                                                 "controller.kind associatron"))
    seg = next((s for s in config.layout.segments if s.kind == "distance"), None)
    limit = max((seg.thresholds_m or (0.0,)) if seg else (0.0,))
    turning = [g.name for g in config.gaits if g.distance_m < limit]
    walking = [g.name for g in config.gaits if g.distance_m >= limit]
    if not turning or not walking:
        problems.append(("controller.kind",
                         f"{kind!r} needs a walking gait and a turning gait (distance_m below "
                         f"{limit:g} m); got walking {walking}, turning {turning}"))
    cpg = config.controller.cpg
    if kind == "cpg" and config.simulation.phase_s != cpg.control_period_s:
        problems.append(("simulation.phase_s",
                         f"{config.simulation.phase_s:g} differs from "
                         f"controller.cpg.control_period_s = {cpg.control_period_s:g}: the CPG's "
                         "control period is controller.cpg.control_period_s; set that "
                         "and drop simulation.phase_s (or make them equal)"))
    if kind == "cpg" and cpg.search_limit_deg >= config.layout.angles.lift_down_deg:
        problems.append(("controller.cpg.search_limit_deg",
                         f"must be below layout.angles.lift_down_deg = "
                         f"{config.layout.angles.lift_down_deg:g} (a searching leg extends), "
                         f"got {cpg.search_limit_deg:g}"))
    return problems


def _online_learning_problems(config: ExperimentConfig) -> Problems:
    """The teacher teaches the Associatron's orthogonal memory (Greville's update keeps a
    projector), so it needs that memory, and the tripod teacher a walking and a turning gait;
    the memory starts with patterns of the gait table, at most `max_patterns`."""
    online = config.learning.online
    key = "learning.online"
    problems: Problems = []
    if online.start_with is not None:
        names = [name for gait in config.gaits for name in gait.patterns]
        unknown = [name for name in online.start_with if name not in names]
        if unknown:
            problems.append((f"{key}.start_with", f"no stored pattern {unknown} in the gait "
                             f"table (its patterns: {names})"))
        if len(set(online.start_with)) != len(online.start_with):
            problems.append((f"{key}.start_with", "names a pattern twice"))
    start = len(online.start_with) if online.start_with is not None else \
        sum(len(g.patterns) for g in config.gaits)
    if online.max_patterns is not None and online.max_patterns < start:
        problems.append((f"{key}.max_patterns", f"{online.max_patterns} is fewer than the "
                         f"{start} patterns the memory starts with"))
    if online.teacher is None:
        return problems
    if config.controller.kind != "associatron":
        problems.append((f"{key}.teacher", f"teaches the Associatron's memory; controller.kind "
                         f"is {config.controller.kind!r} (set it to associatron)"))
    if config.memory.learning != "orthogonal" or config.memory.zero_diagonal:
        problems.append((f"{key}.teacher", "needs memory.learning orthogonal without "
                         "memory.zero_diagonal: the update adds to the projector onto the "
                         "stored patterns"))
    # as _controller_problems (and `gait.switching.turning_gaits`) split the gaits
    seg = next((s for s in config.layout.segments if s.kind == "distance"), None)
    limit = max((seg.thresholds_m or (0.0,)) if seg else (0.0,))
    if all(g.distance_m < limit for g in config.gaits) or \
            all(g.distance_m >= limit for g in config.gaits):
        problems.append((f"{key}.teacher", f"{online.teacher!r} needs a walking gait and a "
                         f"turning gait (distance_m below {limit:g} m)"))
    learned = [g.name for g in config.gaits if g.next is not None]
    if learned:
        problems.append((f"{key}.teacher", f"{online.teacher!r} plays gait tables in phase "
                         f"order; gait {learned[0]!r} is learned (gaits[].next)"))
    return problems


def steps_lasting(duration_s: float, phase_s: float) -> int:
    """The control steps (`recall_steps`) of `phase_s` that last `duration_s`, at least one:
    how a grid gives every controller the same time whatever its control period."""
    return max(1, round(duration_s / phase_s))


def episode_seconds(sim: SimulationConfig, recall_steps: int) -> float:
    """Simulated seconds of one episode: settling, then `recall_steps` phases."""
    return sim.settle_s + recall_steps * sim.phase_s


def run_sizes(config: ExperimentConfig) -> dict[str, tuple[str, int, float]]:
    """(what, episodes, simulated seconds per episode) of each command, keyed by the config
    key that sets its episode count: a simulation run, the recall experiment, the sweep."""
    sim = config.simulation
    recall = config.experiments.recall
    sweep = config.experiments.sweep
    # the fault-free reference once, then each model's faulty conditions (an upper bound:
    # conditions that are the same episodes run once)
    conditions = 1 + len(sweep.fault_models) * (len([k for k in sweep.counts if k])
                                                + len(sweep.intervals))
    return {
        "simulation.recall_steps": ("a simulation run", 1,
                                    episode_seconds(sim, sim.recall_steps)),
        "experiments.recall.poses": ("the recall experiment", recall.poses,
                                     episode_seconds(sim, recall.steps)),
        "experiments.sweep.seeds": ("the sensor-error sweep", conditions * sweep.seeds,
                                    episode_seconds(sim, sim.recall_steps)),
    }


def _run_size_problems(config: ExperimentConfig) -> Problems:
    """Every command's physics work (episodes * seconds / timestep_s) and torso path samples
    (episodes * seconds / path_every_s) are bounded, whatever the single keys allow."""
    sim = config.simulation
    problems: Problems = []
    for key, (what, episodes, seconds) in run_sizes(config).items():
        steps = episodes * seconds / sim.timestep_s
        samples = episodes * seconds / max(sim.path_every_s,
                                           sim.timestep_s * sim.control_substeps)
        if steps > MAX_PHYSICS_STEPS:
            problems.append((key, f"{what} would take {steps:.3g} physics steps ({episodes} "
                                  f"episodes of {seconds:g} s at timestep_s = "
                                  f"{sim.timestep_s:g}); at most {MAX_PHYSICS_STEPS:.0e} "
                                  "are allowed"))
        elif samples > MAX_PATH_SAMPLES:
            problems.append((key, f"{what} would record {samples:.3g} path samples ({episodes} "
                                  f"episodes of {seconds:g} s every {sim.path_every_s:g} s); at "
                                  f"most {MAX_PATH_SAMPLES:.0e} are allowed"))
    return problems


def config_to_yaml(config: ExperimentConfig) -> str:
    """The resolved config as plain YAML (no comments): what a run manifest records."""
    return yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False)


def parse_override(text: str, source: str = "--set") -> tuple[str, Any]:
    """'dotted.key=VALUE' -> (key, value), the value read as a YAML scalar or flow list."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise ConfigError([f"{source}: {text!r}: expected KEY=VALUE with a dotted config key, "
                           "e.g. memory.recall=clamped"])
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        reason = str(exc).splitlines()[0]
        raise ConfigError([f"{source}: {key}: {raw!r} is not a YAML value ({reason})"]) from None
    return key, value


def with_overrides(config: ExperimentConfig, overrides: Mapping[str, Any],
                   source: str = "--set") -> ExperimentConfig:
    """The config with each dotted key set to its value (list items by index, e.g.
    `world.obstacles.0.center`), validated like a config file: ConfigError names the key.
    The dump sets every key, so whether the loop's phase follows the CPG's control period
    is decided on the override keys alone (`_follow_control_period`)."""
    base = config.model_dump(mode="json")
    data = copy.deepcopy(base)
    for key, value in overrides.items():
        node: Any = data
        parts = key.split(".")
        for depth, part in enumerate(parts):
            last = depth == len(parts) - 1
            where = ".".join(parts[: depth + 1])
            if isinstance(node, dict):
                if part not in node:
                    allowed = ", ".join(sorted(node)) or "none"
                    raise ConfigError([f"{source}: {where}: no such config key (allowed: "
                                       f"{allowed})"])
                if last:
                    # a copy: a later dotted key may write into this section, and the
                    # caller's value (a suite's controller section, say) must not change
                    node[part] = copy.deepcopy(value)
                else:
                    node = node[part]
            elif isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ConfigError([f"{source}: {where}: expected a list index 0.."
                                       f"{len(node) - 1}"])
                if last:
                    node[int(part)] = copy.deepcopy(value)
                else:
                    node = node[int(part)]
            else:
                raise ConfigError([f"{source}: {where}: {'.'.join(parts[:depth])} is a value, "
                                   "not a section"])
    given: dict[str, Any] = {}
    for key, value in overrides.items():
        *parents, last = key.split(".")
        node = given
        for part in parents:
            node = node.setdefault(part, {}) if isinstance(node.get(part, {}), dict) else {}
        node[last] = copy.deepcopy(value)  # later keys write into it: never the caller's
    _follow_control_period(data, base, given)
    return config_from_mapping(data, source)
#: The config keys `--seed N` sets: the root of every seed a run draws (episode s of an
#: experiment is seeded (seed, s)); world.terrain.seed and world.obstacle_field.seed follow it
#: while they are null.
SEED_KEY = "seed"


def with_arguments(config: ExperimentConfig, set_texts: Sequence[str] = (),
                   seed: int | None = None) -> tuple[ExperimentConfig, dict[str, Any]]:
    """The config with the command line's overrides laid over it: each `--set KEY=VALUE`
    (`parse_override`), then `--seed N` (the key SEED_KEY), validated together as one file
    is (`with_overrides`). Returns (the config, {dotted key: value} in the order given: what
    a run's manifest records). A ConfigError's lines name the argument that caused each
    problem (`--set simulation.recall_steps=-4: simulation.recall_steps: ...`)."""
    arguments: dict[str, str] = {}  # dotted key -> the argument as typed
    overrides: dict[str, Any] = {}
    for text in set_texts:
        key, value = parse_override(text, f"--set {text}")
        overrides[key], arguments[key] = value, f"--set {text}"
    if seed is not None:
        overrides[SEED_KEY], arguments[SEED_KEY] = seed, f"--seed {seed}"
    if not overrides:
        return config, {}
    try:
        return with_overrides(config, overrides, "--set"), overrides
    except ConfigError as exc:
        raise ConfigError([_named_argument(line, arguments) for line in exc.problems]
                          ) from None


def _named_argument(line: str, arguments: Mapping[str, str]) -> str:
    """A problem line of `with_overrides(..., "--set")` with `--set` replaced by the argument
    whose key the problem is about (the longest key the problem's key starts with)."""
    prefix = "--set: "
    if not line.startswith(prefix):
        return line
    where = line[len(prefix):].split(":", 1)[0].replace("[", ".").replace("]", "")
    owners = [key for key in arguments if where == key or where.startswith(key + ".")]
    if owners:
        return f"{arguments[max(owners, key=len)]}: {line[len(prefix):]}"
    given = ", ".join(arguments.values())
    return f"{line} (with {given})"


# ---------------------------------------------------------------------------------------------
# The example configs (configs/ in the checkout; hexgait/examples in the wheel)

#: Folders of configs/ that are not experiment configs.
_NOT_EXAMPLES = ("calibration", "benchmark")  # benchmark/: suites, not configs


def examples_dir() -> Path:
    """The shipped example configs: inside the installed package, or the checkout's
    configs/ folder."""
    installed = Path(str(resources.files("hexgait").joinpath("examples")))
    return installed if installed.is_dir() else Path(__file__).resolve().parents[1] / "configs"


def example_names() -> list[str]:
    """Names of the example configs (`robust/walsh63` for configs/robust/walsh63.yaml)."""
    root = examples_dir()
    if not root.is_dir():
        return []
    return sorted(p.relative_to(root).with_suffix("").as_posix() for p in root.rglob("*.yaml")
                  if p.relative_to(root).parts[0] not in _NOT_EXAMPLES)


def example_config_text(name: str) -> str:
    """The text of the example config `name` (one of `example_names()`)."""
    if name not in example_names():
        raise KeyError(name)
    return (examples_dir() / f"{name}.yaml").read_text(encoding="utf-8")
