"""The tripod teaching a partial memory in one default episode, and the learned memory alone
(docs/online.md): for each start set and `learning.online.cue`, the patterns added and when,
the refusals, and how many of the tripod's 120 commands the learned memory gives alone.

    PYTHONPATH=. .venv/bin/python scripts/online_teaching.py
"""

from __future__ import annotations

import numpy as np

from hexgait.config import default_config, with_overrides
from hexgait.gait.baselines import build_controller
from hexgait.study.experiments.simulate import run_episode

#: the memory's first patterns; None: the whole gait table
STARTS = (("T1", "T2", "T3", "T4"), ("F1",), ("F1", "F2", "T1", "T2", "T3", "T4"), None)


def same_commands(a, b) -> int:
    return sum(np.allclose(x.command, y.command) for x, y in zip(a.records, b.records,
                                                                  strict=True))


def main() -> int:
    base = default_config()
    tripod = run_episode(with_overrides(base, {"controller.kind": "tripod"}))
    print("| starts with | cue | added (recall: pattern) | refused: consistent, "
          "contradictory | taught = tripod | alone = tripod | alone: first turn |")
    print("|---|---|---|---|---:|---:|---:|")
    for start in STARTS:
        for cue in ("table", "sensed"):
            cfg = with_overrides(base, {"learning.online.teacher": "tripod",
                                        "learning.online.cue": cue,
                                        "learning.online.start_with":
                                            None if start is None else list(start)})
            teaching = build_controller(cfg)
            taught = run_episode(cfg, teaching)
            alone = run_episode(cfg, teaching.memory)
            rec = taught.learning
            added = ", ".join(f"{s}: {n}" for s, n in rec["added_at"]) or "none"
            refused = rec["refused"]
            print(f"| {'all 8' if start is None else ' '.join(start)} | {cue} | {added} | "
                  f"{refused['dependent_consistent']}, {refused['dependent_contradictory']} | "
                  f"{same_commands(taught, tripod)} / 120 | {same_commands(alone, tripod)} / 120"
                  f" | {alone.summary.first_turn_step} |")
    print(f"(the tripod alone first turns at recall {tripod.summary.first_turn_step})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
