"""A worked example of hexgait's Python API, as one would use it in a notebook (each block
is a cell). Run it as a script: `python examples/notebook_tour.py [OUT_DIR]` (needs the
`notebook` extra, pandas: `pip install -e '.[notebook]'`).

1. run an episode in memory (`hexgait.run_episode`), 2. run one into a run folder and read
it back (`hexgait.load_run`: the manifest, the config, pandas DataFrames with one column a
leg and joint), 3. the figures, as matplotlib Figures (the CLI saves the same ones)."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import hexgait

# -- 1. an episode in memory: no files ----------------------------------------------------------
config = hexgait.default_config()
# one dotted key changed, checked as a config file is (what `--set KEY=VALUE` does)
short = hexgait.with_overrides(config, {"simulation.recall_steps": 30})
result = hexgait.run_episode(short)
print(f"in memory: {len(result.records)} recalls, first turn at recall "
      f"{result.summary.first_turn_step}, walked {result.summary.distance_walked_m:.2f} m")
print("qpos at the path samples:", result.motion["qpos"].shape)

# -- 2. a run folder, read back ------------------------------------------------------------------
from hexgait.study.experiments.simulate import simulate  # noqa: E402  (what `hexgait simulate` runs)

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="hexgait-"))
run_dir = simulate(short, out, echo=lambda _line: None)
run = hexgait.load_run(run_dir, pandas=True)  # tables as DataFrames (default: NumPy)
print(f"\n{run.command} run {run.folder.name}: status {run.manifest['status']}, seed "
      f"{run.manifest['seed']}")
print(run.trajectory[["step", "t_s", "pattern", "gait", "L1_touch", "R3_touch"]].head())
# the stance fraction of each leg over the run, from the touch switches at each recall
contact = run.joints[[f"{leg}_contact" for leg in ("L1", "L2", "L3", "R1", "R2", "R3")]]
print("stance fraction:", contact.mean().round(2).to_dict())
# the commanded lift of the left front leg against the sensed one (joints.csv: degrees)
lag = (run.joints["L1_lift_cmd_deg"].shift(1) - run.joints["L1_lift_deg"]).abs().max()
print(f"largest gap between a commanded and the next sensed L1 lift angle: {lag:.1f} deg")

# -- 3. figures ---------------------------------------------------------------------------------
figures = {"gait": hexgait.plots.run_gait_diagram(run),
           "trajectory": hexgait.plots.run_trajectory_figure(run),
           "similarity": hexgait.plots.similarity_figure(result.records)}
for name, figure in figures.items():  # in a notebook, a Figure as a cell's value shows itself
    figure.savefig(out / f"tour_{name}.png", dpi=100)
print(f"\nfigures written to {out}: " + ", ".join(f"tour_{n}.png" for n in figures))
