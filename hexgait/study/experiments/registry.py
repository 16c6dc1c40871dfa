"""What each experiment command gives the generic parts: how `hexgait check` recomputes its
claims (`CLAIM_CHECKS`). A new experiment that makes claims adds its entry here."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hexgait.study.experiments import noise, recall, robustness_run, sensor_sweep
from hexgait.study.rundata.check import ClaimCheck
from hexgait.study.rundata.check import check_run as _check_run

CLAIM_CHECKS: dict[str, ClaimCheck] = {
    "recall": ClaimCheck(
        "similarity.csv", lambda config, manifest: {"similarity.csv"},
        lambda config, run_dir, manifest: recall.recall_claims_from_csv(config, run_dir)),
    "sweep-sensor-errors": ClaimCheck(
        sensor_sweep.SWEEP_DATA, lambda config, manifest: sensor_sweep.sweep_data_files(config),
        lambda config, run_dir, manifest: sensor_sweep.sweep_claims_from_csv(config, run_dir)),
    robustness_run.COMMAND: ClaimCheck(
        robustness_run.EPISODES, lambda config, manifest: set(robustness_run.DATA_FILES),
        robustness_run.claims_from_csv, targets=True),
    noise.COMMAND: ClaimCheck(
        noise.DATA_FILE, lambda config, manifest: {noise.DATA_FILE}, noise.claims_from_csv,
        targets=True),
}


def check_run(run_dir: str | Path) -> tuple[int, list[str]]:
    """`hexgait check`: the run folder verified, with every experiment's claim checks."""
    return _check_run(run_dir, CLAIM_CHECKS)


__all__: list[Any] = ["CLAIM_CHECKS", "check_run"]
