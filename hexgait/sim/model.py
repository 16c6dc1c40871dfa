"""The simulated robot: the MuJoCo hexapod in a world built from the config (floor, obstacle
boxes, start pose), with the sensor models of `hexgait.gait.sensors` between the physics readouts
and the controller.

The physics layer names its readouts (`joint_angles`, `foot_forces`, `range_ahead`,
`torso_pose`); the task (`SimRobot`) owns its seeded randomness; `wait` checks its timing
arithmetic and reports when a phase is not a whole number of physics steps."""

from __future__ import annotations

import functools
import hashlib
import math
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.names import LEGS
from hexgait.sim.terrain import HFIELD_BASE_M, Ground, RobotScale, generate
from hexgait.sim.worlds import world_obstacles

#: Name prefix of the obstacle boxes (body, geom, site and touch sensor) added to the scene.
OBSTACLE_PREFIX = "obstacle_"
#: Name prefix of the terrain's geoms (the hfield geom and the boxes).
TERRAIN_PREFIX = "terrain"
#: Geom group of the ground of a non-flat terrain (floor, hfield, boxes): the spawn rays look
#: at this group only, so they see neither the robot (groups 2, 3) nor the obstacles (0).
TERRAIN_GROUP = 1


class ModelNotFoundError(FileNotFoundError):
    pass


def model_dir() -> Path:
    """The folder with hexapod.xml and scene.xml: inside the installed package, or the
    checkout's models/ folder."""
    candidates = [Path(str(resources.files("hexgait").joinpath("models"))),
                  Path(__file__).resolve().parents[2] / "models"]
    for folder in candidates:
        if (folder / "scene.xml").is_file() and (folder / "hexapod.xml").is_file():
            return folder
    raise ModelNotFoundError("the MuJoCo model (hexapod.xml, scene.xml) was not found; looked in "
                             + " and ".join(str(c) for c in candidates))


def model_file() -> Path:
    return model_dir() / "hexapod.xml"


def build_model(config: ExperimentConfig) -> mujoco.MjModel:
    """scene.xml plus the config's terrain and obstacle boxes, compiled. The flat terrain
    adds nothing: the model is today's floor plane and boxes, byte for byte."""
    return build_spec(config).compile()


def world_xml(config: ExperimentConfig) -> str:
    """The config's whole world (floor, robot, obstacles) as one MJCF document, for
    MuJoCo's own tools (`hexgait export-world`)."""
    import numpy as np

    from hexgait.gait.patterns import PatternCodec, start_joint_angles
    from hexgait.names import JOINTS

    spec = build_spec(config)
    model = spec.compile()  # to_xml writes a compiled spec
    # a keyframe "start": the robot where and as the config starts it (before settling)
    qpos = model.key_qpos[model.keyframe("home").id].copy()
    heading = math.radians(config.start.heading_deg)
    qpos[0:2] = config.start.position
    qpos[3:7] = [math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)]
    start = start_joint_angles(config.start.pose, config.gaits,
                               PatternCodec.from_layout(config.layout))
    for joint, angle in zip(JOINTS, start, strict=True):
        j = model.joint(joint)
        qpos[j.qposadr[0]] = np.clip(angle, *j.range)
    key = spec.add_key()
    key.name, key.qpos = "start", qpos.tolist()
    spec.compile()
    return spec.to_xml()


def build_spec(config: ExperimentConfig) -> mujoco.MjSpec:
    """scene.xml plus the config's terrain and obstacle boxes (world.obstacles and the
    generated ones, `world_obstacles`), as an MjSpec (not compiled)."""
    spec = mujoco.MjSpec.from_file(str(model_dir() / "scene.xml"))
    spec.option.timestep = config.simulation.timestep_s
    terrain = config.world.terrain
    ground = (generate(terrain, config.start, config.seed, robot_scale())
              if terrain.kind != "flat" else None)
    if ground is not None:
        _add_ground(spec, ground)
    height = config.simulation.obstacle_height_m
    boxes = world_obstacles(config.world, config.start, config.seed, config.experiments.grid)
    for i, obstacle in enumerate(boxes):
        yaw = math.radians(obstacle.yaw_deg)
        base = 0.0 if ground is None else _lowest_under(ground, obstacle.center,
                                                        obstacle.size, yaw)
        body = spec.worldbody.add_body()
        body.name = f"{OBSTACLE_PREFIX}{i}"
        body.pos = [obstacle.center[0], obstacle.center[1], base + height / 2]
        body.quat = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        geom = body.add_geom()
        geom.name = f"{OBSTACLE_PREFIX}{i}"
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.size = [obstacle.size[0] / 2, obstacle.size[1] / 2, height / 2]
        geom.rgba = [0.55, 0.55, 0.58, 1.0]
        # A touch sensor over the whole box: any contact force on it is a collision. It works
        # the same for one simulation and for a batch, where contact lists are not exposed.
        site = body.add_site()
        site.name = f"{OBSTACLE_PREFIX}{i}_site"
        site.type = mujoco.mjtGeom.mjGEOM_BOX
        site.size = [obstacle.size[0] / 2 + 0.005, obstacle.size[1] / 2 + 0.005,
                     height / 2 + 0.005]
        site.rgba = [0, 0, 0, 0]
        sensor = spec.add_sensor()
        sensor.name = f"{OBSTACLE_PREFIX}{i}_touch"
        sensor.type = mujoco.mjtSensor.mjSENS_TOUCH
        sensor.objtype = mujoco.mjtObj.mjOBJ_SITE
        sensor.objname = site.name
    return spec


def model_sha256(model: mujoco.MjModel) -> str:
    """The digest of the compiled model (its MJB bytes): same config, same digest."""
    buffer = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return hashlib.sha256(buffer.tobytes()).hexdigest()


@functools.lru_cache(maxsize=1)
def robot_scale() -> RobotScale:
    """The robot's leg length (lift axis to the bottom of the foot, at home, the mean over the
    legs) and foot radius, measured on the compiled robot."""
    m = mujoco.MjModel.from_xml_path(str(model_dir() / "scene.xml"))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.keyframe("home").id)
    mujoco.mj_kinematics(m, d)
    legs, radii = [], []
    for leg in LEGS:
        foot = m.geom(f"{leg}_foot")
        radius = float(foot.size[0])
        legs.append(float(d.xanchor[m.joint(f"{leg}_lift").id][2]
                          - d.geom_xpos[foot.id][2] + radius))
        radii.append(radius)
    return RobotScale(float(np.mean(legs)), float(np.mean(radii)))


def _lowest_under(ground: Ground, center, size, yaw: float) -> float:
    """The lowest ground under a box's footprint (9 x 9 points): the box stands on the
    terrain with no gap under any edge (on a slope its uphill side sinks in)."""
    u, v = np.meshgrid(np.linspace(-0.5, 0.5, 9) * size[0], np.linspace(-0.5, 0.5, 9) * size[1])
    c, s = math.cos(yaw), math.sin(yaw)
    x = center[0] + u * c - v * s
    y = center[1] + u * s + v * c
    return float(ground.height_at(x.ravel(), y.ravel()).min())


def _add_ground(spec: mujoco.MjSpec, ground: Ground) -> None:
    """The ground's floor plane (moved or tilted), hfield and boxes, in TERRAIN_GROUP."""
    floor = spec.geom("floor")
    floor.group = TERRAIN_GROUP
    if ground.tilt_rad:
        # rising along the heading: turn the plane about the horizontal axis z x heading
        ax, ay = -math.sin(ground.tilt_heading), math.cos(ground.tilt_heading)
        half = -ground.tilt_rad / 2
        floor.pos = [ground.tilt_origin[0], ground.tilt_origin[1], ground.floor_z]
        floor.quat = [math.cos(half), ax * math.sin(half), ay * math.sin(half), 0.0]
    else:
        floor.pos = [0.0, 0.0, ground.floor_z]
    if ground.grid is not None:
        h = ground.grid.heights
        low, top = float(h.min()), float(h.max())
        elevation = max(top - low, 1e-6)  # MuJoCo needs a positive elevation
        field = spec.add_hfield()
        field.name = TERRAIN_PREFIX
        field.nrow, field.ncol = h.shape
        field.size = [ground.grid.half[0], ground.grid.half[1], elevation, HFIELD_BASE_M]
        field.userdata = ((h - low) / elevation).ravel().tolist()
        geom = spec.worldbody.add_geom()
        geom.name = TERRAIN_PREFIX
        geom.type = mujoco.mjtGeom.mjGEOM_HFIELD
        geom.hfieldname = field.name
        geom.pos = [ground.grid.center[0], ground.grid.center[1], low]
        geom.group = TERRAIN_GROUP
        geom.material = "groundplane"  # the floor's checker shows the relief's shading
    for k, grid in enumerate(ground.fields):  # a mixed course's heightfield patches
        h = grid.heights
        low, top = float(h.min()), float(h.max())
        elevation = max(top - low, 1e-6)
        field = spec.add_hfield()
        field.name = f"{TERRAIN_PREFIX}_field{k}"
        field.nrow, field.ncol = h.shape
        field.size = [grid.half[0], grid.half[1], elevation, HFIELD_BASE_M]
        field.userdata = ((h - low) / elevation).ravel().tolist()
        geom = spec.worldbody.add_geom()
        geom.name = field.name
        geom.type = mujoco.mjtGeom.mjGEOM_HFIELD
        geom.hfieldname = field.name
        geom.pos = [grid.center[0], grid.center[1], low]
        geom.quat = [math.cos(grid.yaw / 2), 0.0, 0.0, math.sin(grid.yaw / 2)]
        geom.group = TERRAIN_GROUP
        geom.material = "groundplane"
    for i, box in enumerate(ground.boxes):
        geom = spec.worldbody.add_geom()
        geom.name = f"{TERRAIN_PREFIX}_{i}"
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.pos = list(box.center)
        geom.size = list(box.half)
        geom.quat = [math.cos(box.yaw / 2), 0.0, 0.0, math.sin(box.yaw / 2)]
        geom.group = TERRAIN_GROUP
        shade = 0.5 + 0.25 * (i % 2)  # alternate shades so that neighbouring boxes show apart
        geom.rgba = [0.62 * shade + 0.2, 0.55 * shade + 0.2, 0.45 * shade + 0.15, 1.0]
