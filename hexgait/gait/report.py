"""Readable and machine-readable views of a gait memory (what `hexgait patterns` prints)."""

from __future__ import annotations

from typing import Any

import numpy as np

from hexgait.gait import analysis
from hexgait.gait.memory import GaitMemory

_SYMBOL = {1: "+", -1: "-", 0: "0"}


def code_string(memory: GaitMemory, x: np.ndarray) -> str:
    """A pattern as +/-/0 symbols with a bar between segments."""
    parts = ["".join(_SYMBOL[int(v)] for v in x[seg.slice]) for seg in memory.codec.segments]
    return " | ".join(parts)


def patterns_json(memory: GaitMemory) -> dict[str, Any]:
    """Everything needed to check the memory with plain NumPy."""
    return {
        "layout": [{"name": s.name, "size": s.size} for s in memory.codec.segments],
        "patterns": {name: [int(v) for v in memory.patterns.matrix[i]]
                     for i, name in enumerate(memory.patterns.names)},
        "gaits": {name: gait for name, gait in zip(memory.patterns.names,
                                                   memory.patterns.gait_of, strict=True)},
        "memory": memory.matrix.tolist(),
        "learning": memory.settings.learning,
        "zero_diagonal": memory.settings.zero_diagonal,
        "tolerance": memory.settings.tolerance,
    }


def patterns_text(memory: GaitMemory) -> str:
    codec = memory.codec
    names = memory.patterns.names
    width = max(len(n) for n in names)
    lines = [f"Pattern layout ({codec.size} elements, learning: {memory.settings.learning}):"]
    for seg in codec.segments:
        lines.append(f"  {seg.name:<15} {seg.size:>3}  [{seg.start}, {seg.stop})  "
                     f"{seg.kind}, {seg.time}")
    header = " | ".join(s.name for s in codec.segments)
    lines += ["", f"Stored patterns ({header}):"]
    for i, name in enumerate(names):
        lines.append(f"  {name:<{width}}  {code_string(memory, memory.patterns.matrix[i])}"
                     f"   ({memory.patterns.gait_of[i]})")
    rank = analysis.ranks(memory)
    completions = analysis.completions(memory)
    done = analysis.completes_exactly(memory, completions)
    fixed = analysis.fixed_points(memory)
    lines += ["", f"Rank of the stored set: {rank.stored_rank} of {rank.patterns}; "
                  f"of the cue block: {rank.cue_rank} of {rank.patterns}",
              f"Fixed points: {sum(fixed)} of {len(fixed)}; "
              f"completed from the cue alone: {sum(done)} of {len(done)}"]

    lines += ["", "Recall demo: the current part of each pattern, next angles unknown (0):"]
    for i, name in enumerate(names):
        c = completions[i]
        lines.append(f"  cue {name:<{width}} {code_string(memory, memory.cue_of(i))}")
        lines.append(f"   -> {'':<{width}} {code_string(memory, c.state)}   nearest "
                     f"{memory.pattern_name(c.nearest)}, similarity {c.similarity:.0%}, "
                     f"{c.steps} step(s)")
    gaits = list(dict.fromkeys(memory.patterns.gait_of))
    if len(gaits) >= 2:
        lines += ["", "Gait switch (ideal kinematics): recalls until the other gait is recalled,"
                      " the other gait's distance sensed from each stored pose:"]
        for gait in gaits:
            other = next(g for g in gaits if g != gait)
            distance = analysis.gait_distance(memory, other)
            counts = []
            for i, name in enumerate(names):
                if memory.patterns.gait_of[i] == gait:
                    n = analysis.switch_recalls(memory, i, distance)
                    counts.append(f"{name}: {n if n is not None else 'never'}")
            lines.append(f"  {gait} at {distance:g} m -> {other}: " + ", ".join(counts))
    return "\n".join(lines)
