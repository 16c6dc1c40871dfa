"""`hexgait check`: a run folder verified, not trusted. Every file as the manifest recorded it
(SHA-256 and size), every claim of the command recomputed from its data files and compared
with the manifest's, the run's status COMPLETED. Exit 0, 1 (one line per failure) or 2 (not a
hexgait run, or a malformed manifest: one line)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hexgait.config import ExperimentConfig
from hexgait.runs import COMPLETED, MANIFEST, RunFolderError, read_manifest, verify_folder
from hexgait.study.engine.records import manifest_config, one_line
from hexgait.study.engine.runner import completeness_problems
from hexgait.study.engine.table import DataError, same


@dataclass(frozen=True)
class ClaimCheck:
    """How `check` recomputes one command's claims: `data_file` names the file the messages
    cite; `data_files(config, manifest)` every file the claims are recomputed from (all must
    be as the run wrote them); `recompute(config, run_dir, manifest)` the claims, raising
    DataError (one line) on data that cannot give them. Each experiment preset supplies its
    own (`hexgait.study.experiments.registry.CLAIM_CHECKS`): this module imports none."""

    data_file: str
    data_files: Callable[[ExperimentConfig, dict[str, Any]], set[str]]
    recompute: Callable[[ExperimentConfig, Path, dict[str, Any]], list[dict[str, Any]]]


def _recorded_claims(manifest: dict[str, Any], source: str) -> dict[str, dict[str, Any]]:
    claims = manifest.get("claims")
    if not isinstance(claims, list):
        raise RunFolderError(f"{source}: 'claims' is missing or not a list")
    out: dict[str, dict[str, Any]] = {}
    for i, claim in enumerate(claims):
        ok = (isinstance(claim, dict) and isinstance(claim.get("name"), str)
              and isinstance(claim.get("pass"), bool)
              and all(isinstance(claim.get(k), int | float) and not isinstance(claim.get(k), bool)
                      for k in ("value", "threshold")))
        if not ok:
            raise RunFolderError(f"{source}: claims[{i}] is not a claim (a name, a numeric value "
                                 "and threshold, a true/false pass)")
        if claim["name"] in out:
            raise RunFolderError(f"{source}: claims[{i}] repeats {claim['name']!r}")
        out[claim["name"]] = claim
    return out


def _compare_claims(recorded: dict[str, dict[str, Any]], recomputed: list[dict[str, Any]],
                    data_file: str) -> list[str]:
    lines = []
    verdict = {True: "PASS", False: "FAIL"}
    for claim in recomputed:
        name = claim["name"]
        mine = recorded.get(name)
        if not claim["pass"]:
            lines.append(f"FAIL: {name}: measured {claim['value']}, threshold "
                         f"{claim['threshold']} (recomputed from {data_file})")
        if mine is None:
            lines.append(f"FAIL: {name}: missing from the manifest's claims")
            continue
        if mine["pass"] is not claim["pass"]:
            lines.append(f"FAIL: {name}: the manifest says {verdict[mine['pass']]}, "
                         f"{data_file} gives {verdict[claim['pass']]} (value {claim['value']})")
            continue
        for key, value in claim.items():
            if key not in mine or not same(mine[key], value):
                lines.append(f"FAIL: {name}: the manifest's {key} is "
                             f"{one_line(repr(mine.get(key)), 60)}, {data_file} gives "
                             f"{value!r}")
                break
    names = {c["name"] for c in recomputed}
    lines += [f"FAIL: {one_line(name, 100)}: a claim in the manifest that this command does "
              "not make" for name in recorded if name not in names]
    return lines


def check_run(run_dir: str | Path, checks: Mapping[str, ClaimCheck]
              ) -> tuple[int, list[str]]:
    """(exit code, lines): 0 everything verified (every file as recorded, every claim of the
    command recomputed from its data file, agreeing with the manifest, and holding); 1 a claim
    or a file fails, or the run did not complete (then one line); 2 not a hexgait run or a
    malformed manifest (one line). Never raises."""
    run_dir = Path(run_dir)
    try:
        return _check(run_dir, checks)
    except RunFolderError as exc:
        return 2, [one_line(str(exc), 400)]
    except Exception as exc:  # pragma: no cover - a last line of defence: never a traceback
        return 2, [f"{run_dir}: cannot be checked ({type(exc).__name__}: "
                   f"{one_line(str(exc), 120)})"]


def _check(run_dir: Path, checks: Mapping[str, ClaimCheck]) -> tuple[int, list[str]]:
    manifest = read_manifest(run_dir)
    source = str(run_dir / MANIFEST)
    if manifest["status"] != COMPLETED:
        return 1, [f"{run_dir}: run status is {one_line(manifest['status'], 40)}, not "
                   f"{COMPLETED}"]
    command = manifest["command"]
    file_lines, bad = verify_folder(run_dir, manifest)
    lines: list[str] = completeness_problems(run_dir, manifest)
    spec = checks.get(command)
    if spec is None:
        if manifest.get("claims") not in (None, []):
            lines.append(f"FAIL: {source}: lists claims, but {one_line(command, 40)} makes none "
                         "that check can recompute")
        lines += file_lines
        return (1 if lines else 0), lines
    config = manifest_config(manifest, source)
    recorded = _recorded_claims(manifest, source)
    data_file = spec.data_file
    needs = {data_file} | spec.data_files(config, manifest)
    broken = sorted(needs & bad)
    if broken:
        lines.append(f"FAIL: claims not recomputed: {', '.join(broken[:3])} "
                     f"{'is' if len(broken) == 1 else 'are'} not as the run wrote "
                     f"{'it' if len(broken) == 1 else 'them'}")
    else:
        try:
            recomputed = spec.recompute(config, run_dir, manifest)
        except DataError as exc:
            lines.append(f"FAIL: claims not recomputed: {exc}")
        else:
            lines += _compare_claims(recorded, recomputed, data_file)
    lines += file_lines
    return (1 if lines else 0), lines


