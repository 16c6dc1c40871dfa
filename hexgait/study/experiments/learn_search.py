"""Gaits learned by trial and error in simulation (`hexgait learn search`,
docs/learning_search.md): the paper's future work, "have the robot learn the motion
automatically ... multiple gait motion corresponding to various irregular fields".

1. **The cue.** The base memory walks flat ground and the terrain (a terrain of a benchmark
   suite, e.g. a ladder level) on the training seeds; every recall's mismatch counts (feet
   touching while lifted, free while lowered, either) are recorded, and the count that is
   (nearly) never seen on flat ground and most often on the terrain becomes the new gait's
   cue (`learn_cue`).
2. **The search.** CMA-ES (the `cma` library) over the gait's parameters (`learn_gait`: a
   phase table, the high lift angle, the cue's weight), from the base's walking gait lifted
   high (or a seeded random point), restarting with twice the population when it stalls
   (IPOP). Each candidate is the base memory with the candidate stored beside its gaits; it
   walks the terrain on the training seeds as one chunk of the benchmark's engine
   (`metrics.run_chunk` on `plan_chunks`' chunks, through `engine.executors`: here or on
   Dask), scored as the tuner scores (`benchmark_tuning.episode_score`: success, progress
   as a tie-break) minus a penalty per fall.
3. **The choice.** The best few tables are walked again on confirmation seeds; the best over
   both that still passes E1 and the basic motion (`learn_checks`) is written as a config
   file (the base's sections with the new layout and gaits) whose header says how to rebuild
   it, beside a run folder with the search's history.

Same settings, same file: the episodes are seeded, CMA-ES is seeded, and results are put in
plan order whatever executor ran them."""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hexgait.config import ExperimentConfig, default_config, load_config, steps_lasting
from hexgait.reading import ConfigError, read_yaml_mapping
from hexgait.study.engine.plan import Chunk, first_problem, plan_chunks, point_config
from hexgait.study.engine.runner import ChunkOutput
from hexgait.study.experiments import learn_cue, learn_record
from hexgait.study.experiments import learn_gait as lg
from hexgait.study.experiments.learn_record import INFEASIBLE_SCORE, Evaluated, SearchResult

COMMAND = "learn-search"
#: Where the search starts: the base's walking gait lifted high at every lifted slot (the
#: storable table nearest the walking gait: one that shares two poses with a base gait cannot
#: be stored; it is the idea of the hand design of docs/rough.md), the first storable point of
#: a stream of uniform points seeded by the search's seed, or the middle of the box.
STARTS = ("walking", "random", "center")


@dataclass(frozen=True)
class SearchSettings:
    """Everything a search depends on (the manifest and the config's header record it)."""

    terrain: str
    budget: int  # episodes the search may walk (the cue's calibration comes on top)
    base: str | None = None  # a config file; None: the embedded default (the paper's memory)
    suite: str | None = None  # the suite the terrain is from; None: configs/benchmark/default
    seed: int = 0  # CMA-ES's seed is seed + 1 (cma reads 0 as "from the clock")
    start: str = "walking"  # the search's first point: one of STARTS
    seeds: int = 10  # training episodes per candidate: first_seed ..
    first_seed: int = 100
    terrain_seed: int = 1  # world.terrain.seed while training (the benchmark's is the suite's)
    confirm_top: int = 3  # tables walked again on the confirmation seeds ...
    confirm_seeds: int = 20  # ... the seeds after the training ones
    popsize: int = 0  # 0: cma's default, 4 + 3 ln(dimension)
    patience: int = 6  # generations without a better best before a restart (0: none)
    sigma0: float = 0.25  # the initial step, in the unit box of the parameters
    progress_weight: float = 0.1  # per m of progress (benchmark_tuning.episode_score)
    fall_penalty: float = 0.5  # per fall, subtracted from the episode's score
    max_flat_rate: float = 0.005  # the cue: at most this share of flat recalls ...
    min_terrain_rate: float = 0.02  # ... and at least this share of the terrain's

    def as_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @property
    def train_seeds(self) -> list[int]:
        return list(range(self.first_seed, self.first_seed + self.seeds))

    @property
    def check_seeds(self) -> list[int]:
        start = self.first_seed + self.seeds
        return list(range(start, start + self.confirm_seeds))


@dataclass
class Problem:
    """The loaded inputs of a search: the base, the terrain's overrides, the root config of
    the evaluations (the default with the suite's base) and the parameters."""

    settings: SearchSettings
    base: ExperimentConfig
    base_sections: dict[str, Any]  # what the base file sets (the benchmark's config_file)
    terrain: dict[str, Any]
    root: ExperimentConfig
    duration_s: float
    space: lg.GaitSpace
    popsize: int

    def point(self, sections: dict[str, Any], terrain: dict[str, Any]) -> dict[str, Any]:
        """A grid point: the memory's sections on a terrain, lasting the suite's duration."""
        point = {**self.base_sections, **sections, **terrain}
        config = point_config(self.root, point, "learn search")
        point["simulation.recall_steps"] = steps_lasting(self.duration_s,
                                                         config.simulation.phase_s)
        return point

    @property
    def training_terrain(self) -> dict[str, Any]:
        return {**self.terrain, "world.terrain.seed": self.settings.terrain_seed}


default_suite = learn_record.default_suite


def _bad(option: str, value: Any, allowed: str) -> ConfigError:
    return ConfigError([f"{option} {value!r}: {allowed}"])


def prepare(settings: SearchSettings) -> Problem:
    """The inputs, every one checked before anything runs: ConfigError of one line naming
    the option, the value and what is allowed."""
    from hexgait.study.experiments.benchmark_suite import load_suite

    s = settings
    for option, value, low, high in (("--budget", s.budget, 1, 10**6),
                                     ("--seeds", s.seeds, 1, 1000),
                                     ("--first-seed", s.first_seed, 0, 2**31 - 1),
                                     ("--terrain-seed", s.terrain_seed, 0, 2**32 - 1),
                                     ("--seed", s.seed, 0, 2**31 - 2),
                                     ("--confirm-top", s.confirm_top, 1, 100),
                                     ("--confirm-seeds", s.confirm_seeds, 0, 1000),
                                     ("--popsize", s.popsize, 0, 1000),
                                     ("--patience", s.patience, 0, 1000)):
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise _bad(option, value, f"an integer {low}..{high}")
    if s.start not in STARTS:
        raise _bad("--start", s.start, f"one of {', '.join(STARTS)}")
    if not 0 < s.sigma0 <= 1:
        raise _bad("--sigma", s.sigma0, "a number in (0, 1]")
    suite_path = s.suite or default_suite()
    try:
        suite = load_suite(suite_path)
        base = load_config(s.base) if s.base is not None else default_config()
    except ConfigError as exc:
        raise ConfigError([first_problem(exc)]) from None
    if s.terrain not in suite.terrains:
        raise _bad("--terrain", s.terrain, f"one of the terrains of {suite_path}: "
                                           f"{', '.join(suite.terrains)}")
    terrain = suite.terrains[s.terrain]
    root = point_config(default_config(), suite.base, f"{suite_path}: base")
    if point_config(root, terrain, s.terrain).world.terrain.kind == "flat":
        raise _bad("--terrain", s.terrain, "a terrain that is not flat ground (the cue tells "
                                           "it from flat ground)")
    sections = {}
    if s.base is not None:
        dump = base.model_dump(mode="json")
        sections = {key: dump[key] for key in read_yaml_mapping(s.base)}
    try:
        space = lg.space(base)
    except ConfigError as exc:
        raise ConfigError([f"--base {s.base or '<embedded default>'}: {exc.problems[0]}"]
                          ) from None
    popsize = s.popsize or 4 + int(3 * math.log(space.dim))
    need = (1 + popsize) * s.seeds + s.confirm_top * s.confirm_seeds
    if s.budget < need:
        raise _bad("--budget", s.budget, f"at least {need} episodes (the start, one generation "
                                         f"of {popsize} candidates x {s.seeds} seeds and the "
                                         f"confirmation's {s.confirm_top} x "
                                         f"{s.confirm_seeds})")
    duration = suite.duration_s or root.simulation.recall_steps * root.simulation.phase_s
    return Problem(s, base, sections, terrain, root, duration, space, popsize)


# ---------------------------------------------------------------------------------------------
# Running chunks: the engine's executors, in plan order


@dataclass
class Runner:
    """Runs lists of points as chunks on one executor, each point's seeds one chunk, and
    counts the episodes (chunk ids run on across calls, so a Dask key is never reused)."""

    problem: Problem
    execute: Callable[[Sequence[Chunk], Callable[[Chunk], Any]], Any]
    threads: int | None = 1
    episodes: int = 0
    next_id: int = 0

    def rows(self, points: Sequence[dict[str, Any]], seeds: Sequence[int],
             fn: Callable[[Chunk], ChunkOutput] | None = None) -> list[list[dict[str, Any]]]:
        from hexgait.study.experiments.metrics import chunk_runner

        if not points:
            return []
        chunks = plan_chunks(self.problem.root, points, list(seeds), len(seeds),
                             source="learn search")
        chunks = [dataclasses.replace(c, id=self.next_id + i) for i, c in enumerate(chunks)]
        self.next_id += len(chunks)
        fn = fn or chunk_runner(self.threads)
        done = {chunk.id: out.rows for chunk, out in self.execute(chunks, fn)}
        self.episodes += sum(c.episodes for c in chunks)
        return [done[c.id] for c in chunks]


# ---------------------------------------------------------------------------------------------
# The search


def _decode(problem: Problem, cue: lg.Cue, x: Sequence[float], seen: dict[str, Evaluated]
            ) -> Evaluated:
    try:
        cand = problem.space.decode(x)
    except lg.Infeasible as exc:
        return Evaluated(f"infeasible: {exc}", None, None, str(exc))
    if cand.key not in seen:  # the same table again: decided (and walked) once
        try:
            _, sections = lg.candidate_config(problem.base, problem.space, cand, cue)
            seen[cand.key] = Evaluated(cand.key, cand, sections)
        except lg.Infeasible as exc:
            seen[cand.key] = Evaluated(cand.key, cand, None, str(exc))
    return seen[cand.key]


def _or_worst(score: float | None) -> float:
    return INFEASIBLE_SCORE if score is None else score


def cma_seed(seed: int, run: int) -> int:
    """CMA-ES's seed for run `run` (0, then each restart) of a search seeded `seed`: a 32-bit
    number from numpy's SeedSequence([seed, run]) (never 0, which cma reads as the clock)."""
    return int(np.random.SeedSequence([seed, run]).generate_state(1)[0]) or 1


def start_point(problem: Problem, cue: lg.Cue, seen: dict[str, Evaluated],
                rng: np.random.Generator, start: str) -> np.ndarray:
    """A run's first point: "walking" the base's walking gait lifted high, "center" the middle
    of the box, "random" the first of up to 1000 uniform points drawn from `rng` (seeded by
    the search's seed) whose table the memory can store, else the last one drawn."""
    if start == "walking":
        return problem.space.start_point(lg.walking_gait(problem.base))
    if start == "center":
        return np.full(problem.space.dim, 0.5)
    for _ in range(1000):
        x = rng.uniform(size=problem.space.dim)
        if _decode(problem, cue, x, seen).sections is not None:
            break
    return x


def _checked(problem: Problem, runner: Runner, ranked: list[Evaluated],
             echo: Callable[[str], None]) -> tuple[Evaluated, dict[str, dict[str, Any]]]:
    """The first of `ranked` (best first) that passes E1 and the basic motion
    (`learn_checks`), checked in that order until one does, and each check's numbers; when
    none passes, the first."""
    from hexgait.config import with_overrides
    from hexgait.study.experiments import learn_checks

    theirs = learn_checks.motion(problem.base)
    checks: dict[str, dict[str, Any]] = {}
    for e in ranked:
        config = with_overrides(problem.base, e.sections, "learned")
        got = {**learn_checks.e1(config, runner.execute, runner.threads),
               **learn_checks.basic_motion(config, theirs)}
        checks[e.key] = got
        echo(f"checks of {e.key}: E1 {got['e1_within']}/{got['e1_poses']}, basic motion "
             f"{'passed' if got['flat_passed'] else 'FAILED'}")
        if got["e1_passed"] and got["flat_passed"]:
            return e, checks
    return ranked[0], checks


def search(problem: Problem, runner: Runner, echo: Callable[[str], None] = lambda _: None
           ) -> SearchResult:
    """The cue, then CMA-ES (with IPOP restarts) until the next generation would pass the
    budget, then the confirmation of the best tables and the checks of the chosen one."""
    import cma

    s = problem.settings
    started = time.perf_counter()
    cue, cue_rows = learn_cue.calibrate(problem, runner)
    calibration = runner.episodes
    runner.episodes = 0
    feet = "foot" if cue.at_least == 1 else "feet"
    echo(f"cue: at least {cue.at_least} {cue.feet} {feet} mismatching ({calibration} "
         "calibration episodes)")
    seen: dict[str, Evaluated] = {}
    candidates: list[dict[str, Any]] = []
    history: list[dict[str, Any]] = []
    reserve = s.confirm_top * s.confirm_seeds
    order = itertools.count()

    def evaluate(generation: int, xs: Sequence[Sequence[float]]) -> list[float]:
        found = [_decode(problem, cue, x, seen) for x in xs]
        new = list({e.key: e for e in found if e.sections is not None and not e.train
                    }.values())
        points = [problem.point(e.sections, problem.training_terrain) for e in new]
        for e, rows in zip(new, runner.rows(points, s.train_seeds), strict=True):
            e.train, e.order = rows, next(order)
        scores = [e.score(e.train, s) for e in found]
        for i, (e, score) in enumerate(zip(found, scores, strict=True)):
            c = e.candidate
            candidates.append({"generation": generation, "index": i, "score": round(score, 6),
                               **e.summary(e.train), "phases": c.phases if c else None,
                               "lift_high_deg": c.lift_high_deg if c else None,
                               "copies": c.copies if c else None,
                               "feasible": int(e.sections is not None), "reason": e.reason,
                               "table": e.key})
        best = max((e for e in seen.values() if e.train),
                   key=lambda e: (e.score(e.train, s), -e.order), default=None)
        history.append({"generation": generation, "candidates": len(xs),
                        "evaluated": len(new), "infeasible": sum(e.sections is None
                                                                 for e in found),
                        "episodes": runner.episodes,
                        "best_score": round(max(scores), 6),
                        "median_score": round(float(np.median(scores)), 6),
                        "best_so_far": round(best.score(best.train, s), 6) if best else None,
                        "best_so_far_successes": best.summary(best.train)["successes"]
                        if best else None, "run": None, "popsize": None, "sigma": None})
        return scores

    rng = np.random.default_rng(s.seed)
    x0 = start_point(problem, cue, seen, rng, s.start)
    evaluate(0, [x0])
    history[-1].update(run=0, popsize=1)
    run, popsize, generation, stop = 0, problem.popsize, 0, "budget"
    best_so_far, stalled = _or_worst(history[-1]["best_so_far"]), 0

    def strategy(x: Sequence[float]) -> Any:
        return cma.CMAEvolutionStrategy(list(x), s.sigma0, {
            "bounds": [0, 1], "seed": cma_seed(s.seed, run), "popsize": popsize,
            "verbose": -9, "verb_log": 0, "verb_disp": 0})

    es = strategy(x0)
    while True:
        stopped = es.stop()
        if stopped or (s.patience and stalled >= s.patience):
            # IPOP: a restart from a new random point with twice the population
            run, popsize, stalled = run + 1, 2 * popsize, 0
            stop = f"budget after {run} restart(s)"
            reason = ", ".join(sorted(stopped)) if stopped else f"{s.patience} stalled"
            echo(f"restart {run} ({reason}): popsize {popsize}")
            es = strategy(start_point(problem, cue, seen, rng, "random"))
        if runner.episodes + popsize * s.seeds > s.budget - reserve:
            break
        generation += 1
        xs = es.ask()
        scores = evaluate(generation, xs)
        es.tell(xs, [-v for v in scores])
        row = history[-1]
        row.update(run=run, popsize=popsize, sigma=round(float(es.sigma), 6))
        stalled = 0 if _or_worst(row["best_so_far"]) > best_so_far else stalled + 1
        best_so_far = max(best_so_far, _or_worst(row["best_so_far"]))
        echo(f"generation {generation}: best {row['best_score']:.3f}, best so far "
             f"{best_so_far:.3f} ({row['best_so_far_successes']}/{s.seeds}), "
             f"{runner.episodes} episodes, {time.perf_counter() - started:.0f} s")
    ranked = sorted((e for e in seen.values() if e.train),
                    key=lambda e: (-e.score(e.train, s), e.order))[:s.confirm_top]
    if not ranked:
        raise ConfigError(["no candidate of the search was a usable gait; raise --budget"])
    if s.confirm_seeds:
        points = [problem.point(e.sections, problem.training_terrain) for e in ranked]
        for e, rows in zip(ranked, runner.rows(points, s.check_seeds), strict=True):
            e.check = rows

    def overall(e: Evaluated) -> float:
        return e.score([*e.train, *e.check], s)

    ranked.sort(key=lambda e: (-overall(e), e.order))
    best, checks = _checked(problem, runner, ranked, echo)
    confirmation = [{"rank": k + 1, "train_score": round(e.score(e.train, s), 6),
                     "confirm_score": round(e.score(e.check, s), 6) if e.check else None,
                     "overall_score": round(overall(e), 6),
                     **{f"train_{k2}": v for k2, v in e.summary(e.train).items()},
                     **{f"confirm_{k2}": v for k2, v in e.summary(e.check).items()},
                     **checks.get(e.key, {}), "chosen": int(e is best), "table": e.key}
                    for k, e in enumerate(ranked)]
    return SearchResult(s, cue, cue_rows, best, history, candidates, confirmation,
                        runner.episodes, calibration, generation, stop,
                        round(time.perf_counter() - started, 1), problem.popsize)


# ---------------------------------------------------------------------------------------------
# The run folder and the config file (`learn_record`)

def run_search(settings: SearchSettings, out_dir: str | Path, *, save: str | Path | None = None,
               executor: str = "local", scheduler: str | None = None,
               workers: int | None = None, timeout_s: float | None = None,
               threads: int | None = 1, echo: Callable[[str], None] = print
               ) -> tuple[Path, SearchResult]:
    """`hexgait learn search`: the search in a new run folder under `out_dir` (manifest with
    the settings and the command; learned.yaml, history.csv/.md, candidates.csv, cue.csv,
    confirmation.csv), the config also written to `save` when given."""
    from hexgait.study.engine.executors import bind, session

    problem = prepare(settings)
    with session(executor, scheduler=scheduler, workers=workers, timeout_s=timeout_s) as at:
        # a LocalCluster of this session's, or the scheduler given
        execute = bind(executor, scheduler=at, workers=None if at else workers,
                       timeout_s=timeout_s)
        return _run(problem, execute, out_dir, save, executor, threads, echo)


def _run(problem: Problem, execute: Any, out_dir: str | Path, save: str | Path | None,
         executor: str, threads: int | None, echo: Callable[[str], None]
         ) -> tuple[Path, SearchResult]:
    from hexgait.runs import atomic_write, open_run
    from hexgait.study.engine.table import encode_header, encode_rows
    from hexgait.study.experiments.table_files import write_table

    settings = problem.settings
    extra = {"learn_search": {"settings": settings.as_json(),
                              "command": learn_record.command_line(settings),
                              "executor": executor, "parameters": problem.space.names,
                              "popsize": problem.popsize}}
    with open_run(out_dir, COMMAND, problem.base, extra=extra) as run:
        result = search(problem, Runner(problem, execute, threads), echo)
        text = learn_record.learned_yaml(problem, result)
        with atomic_write(run.path / "learned.yaml") as handle:
            handle.write(text)
        write_table(run.path, "history", result.history, learn_record.history_markdown(result))
        for stem, rows in (("candidates", result.candidates), ("cue", result.cue_rows),
                           ("confirmation", result.confirmation)):
            fields = list(rows[0])
            with atomic_write(run.path / f"{stem}.csv", newline="") as handle:
                handle.write(encode_header(fields, f"{stem}.csv") + encode_rows(fields, rows))
        run.update(learn_result={
            "cue": dataclasses.asdict(result.cue), "episodes": result.episodes,
            "calibration_episodes": result.calibration_episodes,
            "generations": result.generations, "stop": result.stop, "wall_s": result.wall_s,
            "best": {"table": result.best.key, "train": result.best.summary(result.best.train),
                     "confirm": result.best.summary(result.best.check),
                     "checks": {k: v for k, v in next(
                         r for r in result.confirmation if r["chosen"]).items()
                         if k.startswith(("e1_", "flat_"))}}})
    if save is not None:
        with atomic_write(save) as handle:
            handle.write(text)
    best = result.best
    echo(f"best: {best.key}; training {learn_record.rate(best, best.train)}, confirmation "
         f"{learn_record.rate(best, best.check)} successes")
    echo(f"run folder: {run.path} (learned.yaml, history.csv, candidates.csv, cue.csv, "
         f"confirmation.csv)" + (f"; written {save}" if save is not None else ""))
    return run.path, result
