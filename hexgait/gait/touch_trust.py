"""Touch trust (docs/irregular_touch.md): the sensing stage that reads the touch switches
against the contact the memory expects, so that a reversed switch reads as an inconsistency
rather than as a cue.

Each foot's expected contact is given by its lift joint's sign in the cue's own code (down:
touching, up: free, dead band: nothing expected); a foot that reads otherwise disagrees.
Per episode, a little state, its numbers from `sensing.touch` (`TouchTrustConfig`):

1. per foot, the rate of its disagreements: a switch reversed for good disagrees in both
   phases, every cycle; past `distrust_above` the foot is masked (read as expected) until
   its rate falls to `trust_below`;
2. the disagreements per recall of the trusted feet (the noise level): switches reversed
   afresh each recall disagree on about two feet a recall, stairs on about one; past
   `noise_above` no weak evidence passes;
3. weak evidence of higher ground (1..`lifted_max` lifted feet touching, at most
   `stance_free_max` standing feet free) confirms once `confirm_count` of the last
   `confirm_window` recalls were evidence; a recall where `strong_count` trusted feet or
   more disagree (more than the reversed switches can make) confirms alone;
4. a confirmation holds for `hold` recalls. While the switches are noise, `when_noisy`
   says: `blind` (no mismatch) or `rough` (the mismatch of one foot: the high step).

The stage writes the mismatch segment (one foot while a confirmation holds, none otherwise)
and the touch segment (the switches of the trusted feet then, the expected contact
otherwise)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from hexgait.config import TouchTrustConfig
from hexgait.names import LEGS, joint_index

if TYPE_CHECKING:
    from hexgait.gait.patterns import PatternCodec

LIFTS = [joint_index(leg, "lift") for leg in LEGS]


@dataclass
class TouchTrust:
    """The touch-trust stage (`hexgait.gait.sensing.SensingStage`) of B episodes."""

    settings: TouchTrustConfig
    codec: PatternCodec
    leg_rate: np.ndarray = field(default_factory=lambda: np.zeros((0, len(LEGS))))
    distrusted: np.ndarray = field(default_factory=lambda: np.zeros((0, len(LEGS)), bool))
    noise: np.ndarray = field(default_factory=lambda: np.zeros(0))
    evidence: np.ndarray = field(default_factory=lambda: np.zeros((0, 1), bool))
    across: np.ndarray = field(default_factory=lambda: np.zeros((0, 1), bool))
    since: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    #: what the last `cue` decided, per episode: passing the mismatch, and the masked feet
    passing: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))

    @classmethod
    def from_parts(cls, settings: TouchTrustConfig, codec: PatternCodec) -> TouchTrust:
        """The stage of `sensing.touch` for the layout of `codec` (which needs a mismatch
        segment: the stage writes it)."""
        if codec.mismatch is None:
            raise ValueError("sensing.touch needs a layout with a mismatch segment")
        stage = cls(settings, codec)
        stage.reset(1)
        return stage

    def reset(self, batch: int) -> None:
        s = self.settings
        self.leg_rate = np.zeros((batch, len(LEGS)))
        self.distrusted = np.zeros((batch, len(LEGS)), dtype=bool)
        self.noise = np.full(batch, s.noise_start)
        self.evidence = np.zeros((batch, s.confirm_window), dtype=bool)
        self.across = np.zeros((batch, s.confirm_window), dtype=bool)
        self.since = np.full(batch, s.hold, dtype=np.int64)  # not passing
        self.passing = np.zeros(batch, dtype=bool)

    def expected(self, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lift signs (B, 6), expected touch (B, 6)): down touching, up free."""
        lift = self.codec.joint_signs(angles)[..., LIFTS]
        return lift, lift < 0

    def step(self, angles: np.ndarray, touch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance the state by one recall: (passing (B,), cleaned touch (B, 6))."""
        s = self.settings
        touch = np.asarray(touch, dtype=bool)
        lift, expect = self.expected(angles)
        known = lift != 0  # in the dead band a foot has no expected contact
        disagree = known & (touch != expect)
        a = 1.0 / s.leg_window
        self.leg_rate = np.where(known, self.leg_rate + a * (disagree - self.leg_rate),
                                 self.leg_rate)
        self.distrusted = np.where(self.leg_rate >= s.distrust_above, True,
                                   np.where(self.leg_rate <= s.trust_below, False,
                                            self.distrusted))
        trusted = ~self.distrusted
        count = (disagree & trusted).sum(axis=1)
        self.noise += (count - self.noise) / s.noise_window
        noisy = self.noise > s.noise_above
        lifted = ((lift > 0) & touch & trusted).sum(axis=1)
        free = ((lift < 0) & ~touch & trusted).sum(axis=1)
        loaded = ~np.isin(np.arange(len(LEGS)), [LEGS.index(g) for g in s.unloaded_feet])
        free_loaded = ((lift < 0) & ~touch & trusted & loaded).sum(axis=1)
        evidence = (~noisy & (lifted >= 1) & (lifted <= s.lifted_max)
                    & (free <= s.stance_free_max))
        across = evidence & (free_loaded >= s.stance_free_min)
        self.evidence = np.concatenate([self.evidence[:, 1:], evidence[:, None]], axis=1)
        self.across = np.concatenate([self.across[:, 1:], across[:, None]], axis=1)
        confirmed = ((evidence & (self.evidence.sum(axis=1) >= s.confirm_count)
                      & self.across.any(axis=1))
                     | (count >= s.strong_count))
        self.since = np.where(confirmed, 0, self.since + 1)
        self.passing = (self.since < s.hold) | (noisy & (s.when_noisy == "rough"))
        use = ((self.since < s.hold) & ~noisy)[:, None] & trusted & known
        return self.passing.copy(), np.where(use, touch, expect | (~known & touch))

    def cue(self, cues: np.ndarray, angles: np.ndarray, touch: np.ndarray,
            distance_m: np.ndarray) -> np.ndarray:
        passing, cleaned = self.step(angles, touch)
        cues[:, self.codec.touch.slice] = self.codec.encode_touch(cleaned)
        cues[:, self.codec.mismatch.slice] = self.codec.mismatch_code(passing.astype(int))
        return cues

    def observe(self, done: object, gaits: Sequence[str]) -> None:
        """Nothing: the stage reads the sensors, not what was recalled."""


def neutral_cues(codec: PatternCodec, cues: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """The cues with touch and mismatch as a blind robot would have them: each foot's
    switch the contact its lift expects (down touching), no mismatch. A copy."""
    out = np.array(cues, copy=True)
    lift = codec.joint_signs(angles)[..., LIFTS]
    out[:, codec.touch.slice] = codec.encode_touch(lift <= 0)
    if codec.mismatch is not None:
        out[:, codec.mismatch.slice] = codec.mismatch_code(np.zeros(len(out), dtype=int))
    return out


__all__ = ["TouchTrust", "neutral_cues"]
