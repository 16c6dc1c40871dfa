"""The one list of legs, joints and sensors that the model, the controller and the firmware
channel map all derive from.

Legs are numbered front to rear on each side: L1 is the left front leg, R3 the right rear one.
Each leg has a swing joint (front-back, the paper's "yaw") and a lift joint (up-down, the
paper's "roll"), a touch switch on its foot; the robot has one distance sensor at the front.
"""

from __future__ import annotations

from typing import Final, Literal

LegName = Literal["L1", "L2", "L3", "R1", "R2", "R3"]
LEGS: Final[tuple[LegName, ...]] = ("L1", "L2", "L3", "R1", "R2", "R3")
LEG_DESCRIPTIONS: Final[dict[str, str]] = {
    "L1": "left front",
    "L2": "left middle",
    "L3": "left rear",
    "R1": "right front",
    "R2": "right middle",
    "R3": "right rear",
}

JointKind = Literal["swing", "lift"]
JOINT_KINDS: Final[tuple[JointKind, ...]] = ("swing", "lift")

#: The 12 joints in the order used by every angle vector in hexgait (leg-major).
JOINTS: Final[tuple[str, ...]] = tuple(f"{leg}_{kind}" for leg in LEGS for kind in JOINT_KINDS)

#: Tripod groups: each holds the robot up while the other steps.
TRIPOD_A: Final[tuple[LegName, ...]] = ("L1", "R2", "L3")
TRIPOD_B: Final[tuple[LegName, ...]] = ("R1", "L2", "R3")

TOUCH_SENSORS: Final[tuple[str, ...]] = tuple(f"{leg}_touch" for leg in LEGS)
DISTANCE_SENSOR: Final[str] = "front_range"
ORIENTATION_SENSOR: Final[str] = "torso_orientation"

#: Columns of the run folders' leg-level records (trajectory.csv, joints.csv), one per leg or
#: joint, derived from the names above so a reader never guesses the order. Joint angles are
#: written in degrees, as configs give them (hexgait.columns: the unit last).
ANGLE_COLUMNS: Final[tuple[str, ...]] = tuple(f"{joint}_deg" for joint in JOINTS)
COMMAND_COLUMNS: Final[tuple[str, ...]] = tuple(f"{joint}_cmd_deg" for joint in JOINTS)
REVERSED_COLUMNS: Final[tuple[str, ...]] = tuple(f"{s}_reversed" for s in TOUCH_SENSORS)
CONTACT_COLUMNS: Final[tuple[str, ...]] = tuple(f"{leg}_contact" for leg in LEGS)

#: Leg states in a gait table: lift (U up, D down, H up high: `layout.angles.lift_high_deg`)
#: then swing (F front, B back).
LegState = Literal["UF", "UB", "DF", "DB", "HF", "HB"]
LEG_STATES: Final[tuple[LegState, ...]] = ("UF", "UB", "DF", "DB", "HF", "HB")


def joint_index(leg: str, kind: str) -> int:
    """Index of a joint in the 12-vector of angles."""
    return LEGS.index(leg) * len(JOINT_KINDS) + JOINT_KINDS.index(kind)  # type: ignore[arg-type]


def leg_state_signs(state: str) -> tuple[int, int]:
    """(lift, swing) signs of a gait-table state: up (or up high) = +1, down = -1; front = +1,
    back = -1."""
    lift = {"U": 1, "H": 1, "D": -1}[state[0]]
    swing = {"F": 1, "B": -1}[state[1]]
    return lift, swing


def leg_state_high(state: str) -> bool:
    """Whether a gait-table state lifts the leg high (H): to `layout.angles.lift_high_deg`."""
    return state[0] == "H"
