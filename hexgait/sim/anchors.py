"""The robot's physical limits that terrain ladders are anchored to (docs/benchmark.md), each
measured on the compiled model by forward kinematics, none typed in:

- `clearance_m`: how high a foot rises at the paper's lift (`layout.angles.lift_up_deg` of the
  embedded default, 25 deg) above where it stands: the step a paper-gait foot can clear;
- `max_clearance_m`: the same at the lift joint's upper limit (the model's joint range): no
  gait of this robot lifts a foot higher;
- `stride_m`: how far a standing foot travels along the body between the paper's swing back
  and swing front angles: the ground one step covers;
- `foot_spacing_m`: the distance between neighbouring feet along the body (front to middle):
  a gap wider than this leaves a foot pair with nothing under it at every position;
- `leg_m`: lift axis to the bottom of the foot (the unit of `world.terrain.difficulty`);
- `friction_cone_deg`: atan of the foot's sliding friction (the foot's priority makes its
  friction the contact's): a stance foot slips on a steeper slope whatever the gait does.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass

import numpy as np

#: The anchors a ladder may name (`Anchors` fields) and what each bounds (docs/benchmark.md).
ANCHOR_MEANING = {
    "clearance_m": "foot clearance at the paper's lift",
    "max_clearance_m": "foot clearance at the lift joint's limit",
    "stride_m": "a foot's travel per step at the paper's swing",
    "foot_spacing_m": "neighbouring feet's spacing along the body",
    "leg_m": "leg length",
    "friction_cone_deg": "the feet's friction cone",
}


@dataclass(frozen=True)
class Anchors:
    clearance_m: float
    max_clearance_m: float
    stride_m: float
    foot_spacing_m: float
    leg_m: float
    friction_cone_deg: float

    def as_dict(self) -> dict[str, float]:
        return {k: round(v, 5) for k, v in asdict(self).items()}


@functools.lru_cache(maxsize=1)
def anchors() -> Anchors:
    """The anchors of the robot with the embedded default's paper gait angles."""
    import mujoco

    from hexgait.config import default_config
    from hexgait.names import LEGS
    from hexgait.sim.model import model_dir, robot_scale

    angles = default_config().layout.angles
    m = mujoco.MjModel.from_xml_path(str(model_dir() / "scene.xml"))
    d = mujoco.MjData(m)

    def feet(lift_rad: float, swing_rad: float) -> np.ndarray:
        mujoco.mj_resetDataKeyframe(m, d, m.keyframe("home").id)
        for leg in LEGS:
            d.qpos[m.jnt_qposadr[m.joint(f"{leg}_lift").id]] = lift_rad
            d.qpos[m.jnt_qposadr[m.joint(f"{leg}_swing").id]] = swing_rad
        mujoco.mj_kinematics(m, d)
        return np.array([d.geom_xpos[m.geom(f"{leg}_foot").id] for leg in LEGS])

    down = math.radians(angles.lift_down_deg)
    stand = feet(down, 0.0)
    rise = feet(math.radians(angles.lift_up_deg), 0.0)[:, 2] - stand[:, 2]
    limit = min(float(m.jnt_range[m.joint(f"{leg}_lift").id][1]) for leg in LEGS)
    top = feet(limit, 0.0)[:, 2] - stand[:, 2]
    front = feet(down, math.radians(angles.swing_front_deg))
    back = feet(down, math.radians(angles.swing_back_deg))
    stride = np.linalg.norm((front - back)[:, :2], axis=1)
    along = np.sort(np.unique(np.round(stand[:, 0], 6)))
    friction = float(m.geom_friction[m.geom(f"{LEGS[0]}_foot").id][0])
    return Anchors(clearance_m=float(rise.min()), max_clearance_m=float(top.min()),
                   stride_m=float(stride.min()), foot_spacing_m=float(np.diff(along).min()),
                   leg_m=robot_scale().leg_m,
                   friction_cone_deg=math.degrees(math.atan(friction)))
