"""The simulated robot: the MuJoCo hexapod in a world built from the config (floor, obstacle
boxes, start pose), with the sensor models of `hexgait.gait.sensors` between the physics readouts
and the controller.

The physics layer names its readouts (`joint_angles`, `foot_forces`, `range_ahead`,
`torso_pose`); the task (`SimRobot`) owns its seeded randomness; `wait` checks its timing
arithmetic and reports when a phase is not a whole number of physics steps."""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import mujoco

from hexgait.config import ExperimentConfig

#: Name prefix of the obstacle boxes (body, geom, site and touch sensor) added to the scene.
OBSTACLE_PREFIX = "obstacle_"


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
    """scene.xml plus the config's obstacle boxes, compiled."""
    return build_spec(config).compile()


def world_xml(config: ExperimentConfig) -> str:
    """The config's whole world (floor, robot, obstacles) as one MJCF document, for
    MuJoCo's own tools (`hexgait export-world`)."""
    import numpy as np

    from hexgait.gait.patterns import start_joint_angles
    from hexgait.names import JOINTS

    spec = build_spec(config)
    model = spec.compile()  # to_xml writes a compiled spec
    # a keyframe "start": the robot where and as the config starts it (before settling)
    qpos = model.key_qpos[model.keyframe("home").id].copy()
    heading = math.radians(config.start.heading_deg)
    qpos[0:2] = config.start.position
    qpos[3:7] = [math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)]
    for joint, angle in zip(JOINTS, start_joint_angles(config), strict=True):
        j = model.joint(joint)
        qpos[j.qposadr[0]] = np.clip(angle, *j.range)
    key = spec.add_key()
    key.name, key.qpos = "start", qpos.tolist()
    spec.compile()
    return spec.to_xml()


def build_spec(config: ExperimentConfig) -> mujoco.MjSpec:
    """scene.xml plus the config's obstacle boxes, as an MjSpec (not compiled)."""
    spec = mujoco.MjSpec.from_file(str(model_dir() / "scene.xml"))
    spec.option.timestep = config.simulation.timestep_s
    height = config.simulation.obstacle_height_m
    for i, obstacle in enumerate(config.world.obstacles):
        yaw = math.radians(obstacle.yaw_deg)
        body = spec.worldbody.add_body()
        body.name = f"{OBSTACLE_PREFIX}{i}"
        body.pos = [obstacle.center[0], obstacle.center[1], height / 2]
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
