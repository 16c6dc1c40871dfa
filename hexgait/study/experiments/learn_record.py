"""The records of `hexgait learn search` (docs/learning_search.md): what each candidate got,
the search's result, the learned config file (whose header says how it was made and the
command that rebuilds it) and the tables of the run folder. The search is `learn_search`;
these take its settings, problem and result."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.study.experiments import learn_gait as lg

#: The score of a candidate that is no usable gait (a real one scores at least -penalty).
INFEASIBLE_SCORE = -1.0


@dataclass
class Evaluated:
    """One distinct candidate: its table (key), config sections and scores."""

    key: str
    candidate: lg.Candidate | None
    sections: dict[str, Any] | None
    reason: str = ""
    order: int = 0  # when it was first evaluated
    train: list[dict[str, Any]] = field(default_factory=list)
    check: list[dict[str, Any]] = field(default_factory=list)

    def score(self, rows: Sequence[dict[str, Any]], s: Any) -> float:
        """The mean episode score (success, progress as a tie-break, a penalty per fall) under
        the settings `s`; INFEASIBLE_SCORE for no usable gait."""
        from hexgait.study.experiments.benchmark_tuning import episode_score

        if self.sections is None or not rows:
            return INFEASIBLE_SCORE
        return float(np.mean([episode_score(r, s.progress_weight) - s.fall_penalty * r["fell"]
                              for r in rows]))

    def summary(self, rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
        """Episodes, successes, mean progress, falls and the mean share of recalls in the
        new gait (how much the cue selected it)."""
        from hexgait.study.experiments.metrics import recall_field

        if not rows:
            return {"episodes": 0, "successes": None, "progress_m": None, "fell": None,
                    "learned_share": None}
        progress = [r["progress_m"] or 0.0 for r in rows]
        share = [r.get(recall_field(lg.GAIT_NAME)) or 0.0 for r in rows]
        return {"episodes": len(rows), "successes": sum(r["success"] for r in rows),
                "progress_m": round(float(np.mean(progress)), 4),
                "fell": sum(r["fell"] for r in rows),
                "learned_share": round(float(np.mean(share)), 4)}


@dataclass
class SearchResult:
    settings: Any  # the search's settings (learn_search.SearchSettings)
    cue: lg.Cue
    cue_rows: list[dict[str, Any]]
    best: Evaluated
    history: list[dict[str, Any]]
    candidates: list[dict[str, Any]]
    confirmation: list[dict[str, Any]]
    episodes: int
    calibration_episodes: int
    generations: int
    stop: str
    wall_s: float
    popsize: int


def default_suite() -> str:
    from hexgait.study.experiments.benchmark_suite import default_suite_path

    return str(default_suite_path())


#: Each setting's command-line option (`hexgait learn search`).
OPTIONS = {"terrain": "--terrain", "budget": "--budget", "base": "--base", "suite": "--suite",
           "seed": "--seed", "start": "--start", "seeds": "--seeds", "first_seed": "--first-seed",
           "terrain_seed": "--terrain-seed", "confirm_top": "--confirm-top",
           "confirm_seeds": "--confirm-seeds", "popsize": "--popsize",
           "patience": "--patience", "sigma0": "--sigma",
           "progress_weight": "--progress-weight", "fall_penalty": "--fall-penalty",
           "max_flat_rate": "--max-flat-rate", "min_terrain_rate": "--min-terrain-rate"}


def shown(path: str | None) -> str | None:
    """A path as the record shows it: relative to the working directory when inside it."""
    if path is None:
        return None
    resolved = Path(path).resolve()
    try:
        return resolved.relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return str(resolved)


def command_line(s: Any) -> str:
    """The command that makes the same config (`s`: the search's settings): the terrain,
    budget, base, suite and seed, and every other setting that is not its default."""
    defaults = {f.name: f.default for f in dataclasses.fields(s)}
    parts = ["hexgait learn search"]
    for name, option in OPTIONS.items():
        value = getattr(s, name)
        if name in ("base", "suite"):
            value = shown(value)
        if value is None or (name not in ("terrain", "budget", "seed")
                             and value == defaults[name]):
            continue
        parts.append(f"{option} {value:g}" if isinstance(value, float) else
                     f"{option} {value}")
    return " ".join(parts)


def _sha256(path: str) -> str:
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _seeds(seeds: Sequence[int]) -> str:
    return f"{seeds[0]}..{seeds[-1]}" if seeds else "none"


def rate(e: Any, rows: Sequence[dict[str, Any]]) -> str:
    got = e.summary(rows)
    return f"{got['successes']}/{got['episodes']}" if got["episodes"] else "-"


def _checks_line(row: dict[str, Any]) -> str:
    if "e1_poses" not in row:
        return "Checks: not run."
    turn = row["flat_first_turn"]
    return (f"Checks: E1 {row['e1_within']}/{row['e1_poses']} poses at 100 % similarity within "
            f"the recall steps (worst first step {row['e1_worst_step']}); basic motion: "
            f"{'passed' if row['flat_passed'] else 'FAILED'}, first turn at recall {turn}, "
            f"clearance {row['flat_clearance_m']} m, collision {bool(row['flat_collided'])}, "
            f"the torso path {'identical to' if row['flat_path_as_base'] else 'differs from'} "
            "the base's.")


def learned_yaml(problem: Any, result: Any) -> str:
    """The learned config: a header saying how it was made and how to rebuild it, then the
    base file's sections with the learned layout and gaits (laid over the embedded default
    like any config file)."""
    import textwrap
    from importlib.metadata import version

    import yaml

    import hexgait
    from hexgait.runs import git_commit

    s, best, cue = problem.settings, result.best, result.cue
    cand = best.candidate
    chosen = next(r for r in result.cue_rows if r["chosen"])
    suite = s.suite or default_suite()
    base = (f"{shown(s.base)} (sha256 {_sha256(s.base)[:16]})" if s.base
            else "the embedded default (the paper's memory)")
    terrain = ", ".join(f"{k}: {v}" for k, v in problem.terrain.items())
    table = "; ".join(f"{leg} {' '.join(cand.legs[leg])}" for leg in cand.legs)
    text = [
        f"Learned by `hexgait learn search` (docs/learning_search.md): gait `{lg.GAIT_NAME}` "
        f"({cand.phases} patterns) stored beside the gaits of {base}, selected by the cue "
        f"learned from the sensing on {s.terrain}.",
        "Rebuild (the same command and seed give this file):",
        f"Made with hexgait {hexgait.__version__} at commit {git_commit() or 'unknown'}, cma "
        f"{version('cma')}, mujoco {version('mujoco')}, numba {version('numba')}.",
        f"Terrain {s.terrain} of {shown(suite)} (sha256 {_sha256(suite)[:16]}): {terrain}; "
        f"trained with world.terrain.seed {s.terrain_seed}.",
        f"Cue: at least {cue.at_least} {cue.feet} {'foot' if cue.at_least == 1 else 'feet'} "
        f"mismatching, "
        f"{chosen['flat_rate']:.4f} of {chosen['flat_recalls']} flat-ground recalls and "
        f"{chosen['terrain_rate']:.4f} of {chosen['terrain_recalls']} {s.terrain} recalls of "
        f"the base walking seeds {_seeds(s.train_seeds)}; {cand.copies} mismatch bits.",
        f"Search: CMA-ES (cma), {len(problem.space.names)} parameters from the {s.start} "
        f"start, popsize {result.popsize} (doubled at each restart after {s.patience} "
        f"generations without a better best: IPOP), sigma0 {s.sigma0:g}, cma seed of run r "
        f"SeedSequence([{s.seed}, r]); {result.generations} generations, {result.episodes} "
        f"of {s.budget} episodes (stop: {result.stop}), plus {result.calibration_episodes} "
        f"for the cue.",
        f"Training seeds {_seeds(s.train_seeds)}: {rate(best, best.train)} successes; "
        f"confirmation seeds {_seeds(s.check_seeds)}: {rate(best, best.check)}.",
        f"Gait: {table}; lift_high_deg {cand.lift_high_deg:g}.",
        _checks_line(next(r for r in result.confirmation if r["chosen"])),
    ]
    lines = [textwrap.fill(line, 98, initial_indent="# ", subsequent_indent="#   ")
             for line in text]
    lines.insert(2, f"#   {command_line(s)}")  # one line, to copy
    header = "".join(line + "\n" for line in lines)
    sections = {**problem.base_sections, **best.sections}
    return header + yaml.safe_dump(sections, sort_keys=False, default_flow_style=None,
                                   width=100)


def history_markdown(result: Any) -> str:
    out = ["| generation | candidates | walked | infeasible | episodes | best | median | "
           "best so far | its successes | run | popsize | sigma |", "|" + "---:|" * 12]
    for r in result.history:
        out.append("| " + " | ".join("" if r[k] is None else f"{r[k]:g}"
                                     if isinstance(r[k], float) else str(r[k])
                                     for k in ("generation", "candidates", "evaluated",
                                               "infeasible", "episodes", "best_score",
                                               "median_score", "best_so_far",
                                               "best_so_far_successes", "run", "popsize",
                                               "sigma")) + " |")
    return "\n".join(out) + "\n"
