"""The sensing front end (docs/irregular.md): stateful stages between the sensors and the
memory's cue. The Associatron's recall depends on its cue alone; what the robot has sensed
before (a switch that has disagreed with the expected contact for a while, the way the
distance changed while turning) enters only through what a stage writes into the cue.

A stage sees the cues the codec encoded from the sensed state of B episodes, may rewrite
its segments, and after the recall sees what was recalled (`observe`), so it can keep state
per episode. `GaitMemory` runs the config's stages in order (`stages_of`); the paper's
memory has none, and reads its sensors directly."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np

from hexgait.config import GaitConfig, SensingConfig

if TYPE_CHECKING:
    from hexgait.gait.patterns import PatternCodec


class SensingStage(Protocol):
    """One stage of the front end, with state per episode of the running batch."""

    def reset(self, batch: int) -> None:
        """Start `batch` episodes, each from the same state every time."""

    def cue(self, cues: np.ndarray, angles: np.ndarray, touch: np.ndarray,
            distance_m: np.ndarray) -> np.ndarray:
        """The cues (B, N) int8 the memory recalls from, given the codec's own encoding of
        the sensed state (angles (B, 12) rad, touch (B, 6), distance (B,) m). May edit
        `cues` in place and return it."""

    def observe(self, done: object, gaits: Sequence[str]) -> None:
        """What was recalled from the cues (the memory's `Completions`: typed loosely, as
        the memory imports this module) and the gait of each nearest stored pattern."""


def stages_of(sensing: SensingConfig, gaits: Sequence[GaitConfig], codec: PatternCodec
              ) -> tuple[SensingStage, ...]:
    """The stages `sensing` (a config's `sensing` section) switches on, in the order they
    run: touch trust first (it cleans the touch and mismatch segments), then the turn (it
    reads the distance; `gaits` say which side each turning gait turns to)."""
    stages: list[SensingStage] = []
    if sensing.touch.enabled:
        from hexgait.gait.touch_trust import TouchTrust

        stages.append(TouchTrust.from_parts(sensing.touch, codec))
    if sensing.turn.enabled:
        from hexgait.gait.turn_sense import TurnSense

        stages.append(TurnSense.from_parts(sensing.turn, gaits, codec))
    return tuple(stages)


__all__ = ["SensingStage", "stages_of"]
