"""`hexgait robustness`: the run folder of one layout's robustness measurement
(`robustness.evaluate`), its tables as docs/robustness.md quotes them, and the claims
recomputed from its CSV files for `hexgait check`.

The folder holds episodes.csv (one row an episode: world, condition, seed, progress along the
start heading, fell, collided, turned, share of turning recalls, deviation from the same
seed's fault-free run), noise.csv (target 4: cues tried and recalled exactly, by flip count),
patterns.csv (each stored pattern: fixed point, cue completed), robustness.md (the summary row
and the per-target table) and a manifest whose claims are the targets (`target_claims`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from hexgait.config import ExperimentConfig
from hexgait.gait.memory import GaitMemory
from hexgait.runs import RunFolderError, atomic_write, open_run
from hexgait.study.engine.records import Progress
from hexgait.study.engine.table import DataError, csv_rows, typed, write_csv
from hexgait.study.experiments import robustness as rb

COMMAND = "robustness"
EPISODES, NOISE, PATTERNS, REPORT = "episodes.csv", "noise.csv", "patterns.csv", "robustness.md"
DATA_FILES = frozenset({EPISODES, NOISE, PATTERNS})
REGENERATE = "hexgait robustness"


# ---------------------------------------------------------------------------------------------
# The tables


def _mark(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def markdown(r: dict[str, Any]) -> str:
    """One layout's table: a row per measured target, the numbers behind its verdict."""
    lines = [f"### {r['config']} (N = {r['size']}, {r['seeds']} seeds, {r['wall_s']} s)", "",
             "| target | measured | result |", "|---|---|---|"]
    if "keeps_walking" in r:
        lines.append(_walking_line(r["keeps_walking"]))
    if "degrades" in r:
        lines.append(_degrades_line(r["degrades"]))
    if "selects" in r:
        lines.append(_selects_line(r))
    if "memory" in r:
        m = r["memory"]
        lines.append(
            f"| 4 remembers well | 1 flip {m['noise_1']:.3f} (>= {rb.NOISE_1}), 2 flips "
            f"{m['noise_2']:.3f} (>= {rb.NOISE_2}); fixed points {m['fixed_points']}/"
            f"{m['patterns']}, completed {m['completed']}/{m['patterns']} | "
            f"{_mark(m['pass'])} |")
    return "\n".join(lines) + "\n"


def _selects_line(r: dict[str, Any]) -> str:
    s = r["selects"]
    bad = [p for p, v in s["starts"].items()
           if v["turned"] < r["seeds"] or v["collided"] or v["fell"]]
    return (f"| 3 selects from anywhere | {len(s['starts']) - len(bad)}/{len(s['starts'])} start "
            "poses turn and never collide"
            + (": fails " + ", ".join(f"{p} (turned {s['starts'][p]['turned']}, collided "
                                      f"{s['starts'][p]['collided']})" for p in bad)
               if bad else "")
            + f" | {_mark(s['pass'])} |")


def _walking_line(w: dict[str, Any]) -> str:
    prog = ", ".join(f"{v:.2f}" for v in w["progress"].values())
    pairs = w["pairs"].values()
    return (
        f"| 1 keeps walking | progress / fault-free for k = 0..6: {prog}; fixed pairs "
        f"{min(pairs):.2f}..{max(pairs):.2f}; worst k <= 2: {w['worst_k_le_2']:.2f} "
        f"(>= {rb.PROGRESS_K2}), k <= 4: {w['worst_k_le_4']:.2f} (>= {rb.PROGRESS_K4}); falls "
        f"{w['falls']}; fault-free {w['fault_free_progress_m']:.2f} m; open ground turning "
        + ", ".join(f"{v:.3f}" for v in w["open_turn_fraction"].values())
        + f" (< {rb.TURN_FRACTION}), net " + ", ".join(f"{v:.2f}" for v in
                                                   w["open_progress_m"].values())
        + f" m | {_mark(w['pass'])} |")


def _degrades_line(d: dict[str, Any]) -> str:
    return (
        "| 2 degrades gracefully | deviation (m) k = 0..6: "
        + ", ".join(f"{v:.2f}" for v in d["deviation_by_k_m"])
        + f" (rho {d['rho_k']:.2f}, largest step {d['largest_step_share_k']:.0%}); random "
        "n = 1, 2, 3, 5, 10, 20: " + ", ".join(f"{v:.2f}" for v in d["deviation_by_n_m"])
        + f" (rho {d['rho_n']:.2f}, largest step {d['largest_step_share_n']:.0%})"
        + ("; immune: no fault moves the walk" if d["immune"] else "")
        + f" | {_mark(d['pass'])} |")


SUMMARY_HEADER = ("| config | N | 1 keeps walking: worst progress k<=2 / k<=4, open turning k<=2, "
                  "falls | 2 degrades: rho k / rho n, largest step | 3 start poses ok | "
                  "4 noise 1 / 2 flips |\n|---|---:|---|---|---|---|")


def summary_row(r: dict[str, Any]) -> str:
    """The layout's row of docs/robustness.md's summary table ("not run": a target left out)."""
    walk = deg = starts = noise = "not run"
    if "keeps_walking" in r:
        w = r["keeps_walking"]
        walk = (f"{w['worst_k_le_2']:.2f} / {w['worst_k_le_4']:.2f}, "
                f"{max(w['open_turn_fraction'].values()):.3f}, {w['falls']} "
                f"**{_mark(w['pass'])}**")
    if "degrades" in r:
        d = r["degrades"]
        deg = ("immune (deviation 0)" if d["immune"] else
               f"{d['rho_k']:.2f} / {d['rho_n']:.2f}, "
               f"{max(d['largest_step_share_k'], d['largest_step_share_n']):.0%}")
        deg += f" **{_mark(d['pass'])}**"
    if "selects" in r:
        s = r["selects"]
        ok = sum(v["turned"] == r["seeds"] and not v["collided"] and not v["fell"]
                 for v in s["starts"].values())
        starts = f"{ok}/{len(s['starts'])} **{_mark(s['pass'])}**"
    if "memory" in r:
        m = r["memory"]
        noise = f"{m['noise_1']:.3f} / {m['noise_2']:.3f} **{_mark(m['pass'])}**"
    return f"| {r['config']} | {r['size']} | {walk} | {deg} | {starts} | {noise} |"


def summary(results: Sequence[dict[str, Any]]) -> str:
    """One row per layout: the headline number of each target and PASS/FAIL."""
    return "\n".join([SUMMARY_HEADER, *(summary_row(r) for r in results)]) + "\n"


def report(results: Sequence[dict[str, Any]]) -> str:
    """The summary table, then each layout's table."""
    return summary(results) + "\n" + "\n".join(markdown(r) for r in results)


# ---------------------------------------------------------------------------------------------
# The run folder



def run_robustness(config: ExperimentConfig, label: str, out_dir: str | Path = "results", *,
                   seeds: int, targets: frozenset[int] = rb.TARGETS, quick: bool = False,
                   progress: Progress | None = None,
                   echo: Callable[[str], None] = print) -> tuple[Path, dict[str, Any]]:
    """Measure one layout into a new run folder; (the folder, the result)."""
    from hexgait.sim.model import model_file

    started = time.perf_counter()
    extra = {"label": label, "seeds": seeds, "targets": sorted(targets), "quick": quick,
             "noise_samples": rb.QUICK_SAMPLES if quick else rb.FULL_SAMPLES,
             "regenerate": REGENERATE}
    with open_run(out_dir, COMMAND, config, model_path=model_file(), extra=extra) as run:
        result, measured = rb.evaluate(config, label, seeds=seeds, quick=quick,
                                       targets=targets, progress=progress)
        write_csv(run.path / EPISODES, rb.EPISODE_FIELDS, measured.episodes, exact=True)
        write_csv(run.path / NOISE, rb.NOISE_FIELDS, measured.noise, exact=True)
        write_csv(run.path / PATTERNS, rb.PATTERN_FIELDS, measured.patterns, exact=True)
        with atomic_write(run.path / REPORT) as f:
            f.write(report([result]))
        claims = rb.target_claims(result, targets)
        run.update(claims=claims, size=result["size"],
                   wall_seconds=round(time.perf_counter() - started, 3))
    failed = sorted({c["target"] for c in claims if not c["pass"]})
    echo(f"robustness: {label}: targets {','.join(map(str, sorted(targets)))} measured with "
         f"{seeds} seed(s) in {result['wall_s']} s; "
         + (f"missed: {', '.join(map(str, failed))}" if failed else "all met"))
    echo(f"run folder: {run.path}")
    return run.path, result


# ---------------------------------------------------------------------------------------------
# Recomputed by `hexgait check`

_EPISODE_KINDS = {"world": str, "condition": str, "sensors": int, "interval": int, "legs": str,
                  "timing": str, "start_pose": str, "seed": int, "progress_m": float,
                  "fell": int, "collided": int, "turned": int, "turn_fraction": float,
                  "deviation_m": float}
_FLAGS = ("fell", "collided", "turned")


def _episode_row(line: int, row: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, kind in _EPISODE_KINDS.items():
        if key == "deviation_m" and row["world"] == "start":
            if row[key] != "":
                raise DataError(f"{EPISODES}: line {line}: a start-pose episode has no "
                                "deviation")
            out[key] = ""
            continue
        value = typed(EPISODES, line, row[key], kind)
        if kind is float and not math.isfinite(value):
            raise DataError(f"{EPISODES}: line {line}: {key} {row[key]!r} is not finite")
        if key in _FLAGS and value not in (0, 1):
            raise DataError(f"{EPISODES}: line {line}: {key} {row[key]!r} is not 0 or 1")
        out[key] = value
    return out


def read_measured(run_dir: Path, poses: list[str]) -> rb.Measured:
    """The rows of a run folder's CSV files (DataError: a file that cannot give them)."""
    episodes = [_episode_row(line, row) for line, row in
                enumerate(csv_rows(run_dir, EPISODES, rb.EPISODE_FIELDS), start=2)]
    noise = [{k: typed(NOISE, line, row[k], int) for k in rb.NOISE_FIELDS}
             for line, row in enumerate(csv_rows(run_dir, NOISE, rb.NOISE_FIELDS), start=2)]
    patterns = []
    for line, row in enumerate(csv_rows(run_dir, PATTERNS, rb.PATTERN_FIELDS), start=2):
        flags = {k: typed(PATTERNS, line, row[k], int) for k in ("fixed_point", "completed")}
        if any(v not in (0, 1) for v in flags.values()):
            raise DataError(f"{PATTERNS}: line {line}: fixed_point and completed are 0 or 1")
        patterns.append({"pattern": row["pattern"], "gait": row["gait"], **flags})
    return rb.Measured(episodes, noise, patterns, poses)


def _settings(manifest: dict[str, Any]) -> tuple[int, frozenset[int], bool]:
    seeds, targets, quick = (manifest.get(k) for k in ("seeds", "targets", "quick"))
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise RunFolderError(f"manifest.json: 'seeds' is not a positive whole number: {seeds!r}")
    if (not isinstance(targets, list) or not targets
            or not all(type(t) is int and t in rb.TARGETS for t in targets)):
        raise RunFolderError(f"manifest.json: 'targets' is not a list of 1, 2, 3, 4: "
                             f"{str(targets)[:60]}")
    if not isinstance(quick, bool):
        raise RunFolderError(f"manifest.json: 'quick' is not true or false: {quick!r}")
    return seeds, frozenset(targets), quick


def claims_from_csv(config: ExperimentConfig, run_dir: Path, manifest: dict[str, Any]
                    ) -> list[dict[str, Any]]:
    """The targets' claims recomputed from episodes.csv, noise.csv and patterns.csv, for the
    seeds, targets and --quick the manifest records."""
    seeds, targets, quick = _settings(manifest)
    memory = GaitMemory.from_config(config)
    measured = read_measured(run_dir, rb.start_poses(memory))
    if 4 in targets and [r["pattern"] for r in measured.patterns] != list(
            memory.patterns.names):
        raise DataError(f"{PATTERNS}: the patterns are not the config's "
                        f"{', '.join(memory.patterns.names)}")
    result = {"seeds": seeds,
              **rb.summarize(measured, seeds=seeds, quick=quick, targets=targets)}
    return rb.target_claims(result, targets)
