"""A Gymnasium environment of the robot (docs/gym.md): `hexgait/Hexapod-v0` (the 12 joint
targets a step), `hexgait/HexapodPattern-v0` (a stored pattern a step), their vector form on
the batch physics, and the controllers as policies (`hexgait.env.policies`). Needs the
`gym` extra: `pip install hexgait[gym]`."""

try:
    import gymnasium as gym
except ImportError as exc:  # one line naming the extra, no traceback of ours
    raise ImportError("hexgait.env needs Gymnasium: pip install 'hexgait[gym]'") from exc

from hexgait.env.core import RewardWeights
from hexgait.env.hexapod import HexapodEnv, HexapodVectorEnv

__all__ = ["ENV_ID", "PATTERN_ENV_ID", "HexapodEnv", "HexapodVectorEnv", "RewardWeights"]

ENV_ID = "hexgait/Hexapod-v0"
PATTERN_ENV_ID = "hexgait/HexapodPattern-v0"

for _id, _kwargs in ((ENV_ID, {}), (PATTERN_ENV_ID, {"discrete": True})):
    if _id not in gym.registry:  # a reload must not register twice
        gym.register(_id, entry_point="hexgait.env.hexapod:HexapodEnv",
                     vector_entry_point="hexgait.env.hexapod:HexapodVectorEnv",
                     kwargs=_kwargs)
