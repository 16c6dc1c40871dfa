"""Which stored gaits are the turning ones, and where in a run the memory switched to them:
the one home of gait-switch detection for simulation, the real robot and the figures."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from hexgait.config import GaitConfig, LayoutConfig


def turning_gaits(gaits: Sequence[GaitConfig], layout: LayoutConfig) -> frozenset[str]:
    """Gaits of the table stored with an obstacle reading (nearer than the layout's distance
    code's largest threshold): the turning gaits. A controller computes it once
    (`GaitController.turning`); whatever reads its records takes that set."""
    seg = next(s for s in layout.segments if s.kind == "distance")
    limit = max(seg.thresholds_m or (0.0,))
    return frozenset(g.name for g in gaits if g.distance_m < limit)


@dataclass(frozen=True)
class GaitSwitches:
    """The switches to a turning gait in a sequence of recalls."""

    steps: tuple[int, ...]  # recalls that selected turning right after a forward one
    forward_after_turn: bool  # a forward recall came after the first switch

    @property
    def first(self) -> int | None:
        return self.steps[0] if self.steps else None

    @property
    def count(self) -> int:
        return len(self.steps)


def gait_switches(gaits: Sequence[str], turning: frozenset[str] | set[str]) -> GaitSwitches:
    """Switches in the gait names of consecutive recalls. The very first recall, from the
    start pose, selects a gait but switches none."""
    is_turning = [g in turning for g in gaits]
    steps = tuple(k for k in range(1, len(is_turning)) if is_turning[k] and not is_turning[k - 1])
    forward_after = bool(steps) and not all(is_turning[steps[0]:])
    return GaitSwitches(steps, forward_after)
