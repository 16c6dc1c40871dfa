"""What a learned memory must still do besides walking its terrain (`hexgait learn search`,
docs/learning_search.md): the paper's E1 (every random pose reaches 100 % similarity within
`experiments.recall.within_steps` recalls, `hexgait recall`) and its basic motion on flat
ground (the default world: straight, a turn before the box, no collision, no fall, `hexgait
simulate`), the same episode as the base memory walks. The search keeps the best confirmed
table that passes both."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from functools import partial
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig


def e1(config: ExperimentConfig, execute: Callable[[Iterable[Any], Callable], Any],
       threads: int | None = None) -> dict[str, Any]:
    """E1 of the config (its recall chunks through `execute`, an engine executor): poses,
    those at 100 % within the steps, never, the worst first step, passed."""
    from hexgait.study.experiments.recall import recall_chunks, run_recall_chunk

    chunks = recall_chunks(config)
    fn = partial(run_recall_chunk, nthread=threads) if threads else run_recall_chunk
    done = {chunk.id: out.record["first_full"] for chunk, out in execute(chunks, fn)}
    first = [f for c in chunks for f in done[c.id]]
    within = config.experiments.recall.within_steps
    reached = [f for f in first if f is not None]
    ok = sum(f <= within for f in reached)
    return {"e1_poses": len(first), "e1_within": ok, "e1_never": len(first) - len(reached),
            "e1_worst_step": max(reached) if reached else None,
            "e1_passed": int(ok == len(first))}


def motion(config: ExperimentConfig) -> Any:
    """The basic-motion episode of a config as `hexgait simulate` walks it (its own world and
    start, the nominal robot), in memory: an `EpisodeResult`."""
    from hexgait.study.experiments.simulate import run_episode

    return run_episode(config)


def basic_motion(config: ExperimentConfig, theirs: Any) -> dict[str, Any]:
    """The config's basic-motion episode against the base's (`motion(base)`): its first turn,
    clearance, collision and fall, whether its torso path is the base's, and passed (a turn,
    no collision, no fall, forward again after the turn)."""
    mine = motion(config)
    s = mine.summary
    same = (mine.path.shape == theirs.path.shape
            and bool(np.array_equal(mine.path, theirs.path)))
    passed = (s.first_turn_step is not None and not s.collided and not s.fell
              and not s.unstable and s.forward_after_turn)
    return {"flat_first_turn": s.first_turn_step,
            "flat_clearance_m": None if s.min_clearance_m is None
            else round(s.min_clearance_m, 4),
            "flat_collided": int(s.collided), "flat_fell": int(s.fell),
            "flat_path_as_base": int(same), "flat_passed": int(passed)}
