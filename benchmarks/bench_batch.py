"""Batch speed of the experiments, against baselines measured in the same run.

    python benchmarks/bench_batch.py [--poses 100] [--steps 30] [--threads N] [--serial 10]
                                     [--terrain heightfield] [--json PATH]
                                     [--growth 10,100,1000,4000] [--growth-steps 10]
                                     [--growth-terrain-steps 2]

1. `hexgait recall`'s closed loop (the poses in lockstep on mujoco.batch.Batch, batched encode,
   recall and decode), in physics steps per second summed over episodes;
2. the same model stepped on a bare Batch with the same thread count, episodes and number of
   physics steps: replaying the closed loop's recorded controls from its start state, with
   the per-episode model fields the loop's world made (randomized servo gains and foot
   friction), so the same physics without the controller, checked to end in the loop's
   final state to the bit (the fair baseline), and standing at the home pose in
   the same chunks and in one call per phase (less contact work than walking);
3. the same episodes one at a time in a plain Python loop (SimRobot + controller.run_loop),
   measured on `--serial` of them;
4. `hexgait --help` start-up time against `python -c pass`;
5. numba compile time of the recall kernels: cold (empty cache) and warm (cache filled);
6. items 1 and 2 again on a terrain (`--terrain`, default a heightfield at difficulty 0.5,
   docs/terrain.md; `none` skips it): the closed loop against the bare replay of its
   controls on the same terrain model;
7. the growth table (`--growth`, `none` skips it): items 1 and 2 at each batch size B, on
   flat ground with `--growth-steps` recalls and on the terrain with
   `--growth-terrain-steps`, each B in a fresh process, with the peak resident memory of
   the closed loop and the memory it held per episode, and per episode added from the
   row before (JSON `growth`, `growth_terrain`).

Loop and replay run in back-to-back pairs, the order alternating; a ratio is the median over
the pairs of replay time / loop time, so the machine's drift between pairs cancels (the best
of each alone, `ratio_best_of`, compares runs minutes apart). The replay steps exactly the
simulations the loop stepped. Each loop also times its own physics calls (a stopwatch on the
physics backend): `physics_share_in_loop`, a second reading of the same ratio taken inside one
run (the median over the loop runs).

Absolute rates depend on the machine and its load; compare the ratios.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
import tempfile
import time

import mujoco
import mujoco.batch
import numpy as np

from hexgait.config import _default_mapping, _merge, config_from_mapping, default_config
from hexgait.gait.controller import run_loop
from hexgait.sim.physics import MujocoBatch
from hexgait.sim.robot import SimRobot
from hexgait.sim.runner import run_episodes
from hexgait.sim.world import default_threads
from hexgait.study.experiments.recall import recall_setup


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def bare_batch(model, nsim: int, nthread: int, total_steps: int, chunk: int) -> float:
    batch = mujoco.batch.Batch(model, nsim, nthread, persistent=True)
    batch.reset(keyframe=model.keyframe("home").id)
    t = time.perf_counter()
    done = 0
    while done < total_steps:
        n = min(chunk, total_steps - done)
        batch.step(nstep=n, stage=mujoco.mjtStage.mjSTAGE_VEL)
        done += n
    return time.perf_counter() - t


class TimedPhysics(MujocoBatch):
    """`mujoco.batch` with a stopwatch on its step calls: how much of the closed loop's own
    time is physics, measured inside the same run (immune to the machine's drift between
    runs; costs two clock reads a control chunk)."""

    def __init__(self, model, nsim: int, nthread: int):
        super().__init__(model, nsim, nthread)
        self.seconds = 0.0

    def step(self, nstep: int, ids=None):
        t = time.perf_counter()
        try:
            return super().step(nstep, ids)
        finally:
            self.seconds += time.perf_counter() - t


def record_controls(world_cls):
    """Patch BatchWorld so that a run records its start state, its per-episode model fields
    and every chunk's controls and the simulations it stepped (None: all), so that a replay
    does exactly its physics (`replay` checks it ends in the run's final state)."""
    log = {"ctrl": [], "ids": []}
    original = world_cls._chunk

    def chunk(self):
        if "state" not in log:
            log["state"] = self.physics.state()
            # the model fields the world made per episode (randomized gains, friction):
            # without them a replay is other physics (a different trajectory)
            batch = self.physics.batch
            log["model"] = {name: values.copy() for name in sorted(mujoco.batch.MODEL_FIELDS)
                            if (values := batch.expanded(name)) is not None}
        ids = None if self.active.all() else np.flatnonzero(self.active)
        original(self)
        if ids is None or ids.size:
            log["ctrl"].append(self.ctrl.copy())
            log["ids"].append(ids)

    world_cls._chunk = chunk
    return log, lambda: setattr(world_cls, "_chunk", original)


def replayed_steps(log: dict, substeps: int) -> int:
    """Physics steps summed over simulations that the recorded run (and its replay) did."""
    nsim = log["state"].shape[0]
    return substeps * sum(nsim if ids is None else ids.size for ids in log["ids"])


def replay(model, nthread: int, log: dict, substeps: int,
           final: np.ndarray | None = None) -> float:
    """The recorded controls on a bare Batch with the recorded per-episode model fields, from
    the recorded start, stepping the simulations the run stepped: the same physics, which
    `final` (the run's final state, if given) checks to the bit, after the clock stops. The
    time includes making the Batch and its model fields, as the closed loop's does."""
    nsim = log["state"].shape[0]
    t = time.perf_counter()
    batch = mujoco.batch.Batch(model, nsim, min(nthread, nsim), persistent=True)
    for name, values in log["model"].items():
        batch.expand(name)[:] = values
    batch.state[:] = log["state"]
    ctrl = batch.bind("ctrl")
    batch.forward()
    for c, ids in zip(log["ctrl"], log["ids"], strict=True):
        ctrl[:] = c
        batch.step(ids=ids, nstep=substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
    seconds = time.perf_counter() - t
    if final is not None and not np.array_equal(batch.state, final):
        differ = np.flatnonzero((batch.state != final).any(axis=1))
        raise RuntimeError(f"the replay is not the closed loop's physics: simulations "
                           f"{differ.tolist()} end in another state")
    return seconds


def loop_against_replay(run_config, memory, model, specs, steps: int, threads: int,
                        repeat: int, warm: bool = True) -> dict:
    """The closed loop against the bare replay of its own controls in `repeat` pairs, run
    back to back, the order alternating (loop then replay, replay then loop, ...). `ratio`
    is the median over the pairs of replay time / loop time: a pair's two runs are seconds
    apart, so the machine's drift (which moves one run by 10 % against another minutes away
    on these shared machines) mostly cancels inside it, and the median drops a pair a burst
    hit. The rates are of the best run of each; `ratio_best_of` their quotient. Also the
    share of each loop run spent in the physics calls (the median over the runs).
    `warm`: a first, untimed run (numba, allocation)."""
    from hexgait.sim.world import BatchWorld

    def closed_loop():
        return run_episodes(run_config, specs, memory, steps=steps, nthread=threads,
                            model=model, backend=TimedPhysics)

    if warm:
        closed_loop()
    log, restore = record_controls(BatchWorld)
    try:
        recorded = closed_loop()
    finally:
        restore()
    final = recorded.world.physics.state()
    substeps = run_config.simulation.control_substeps
    total = replayed_steps(log, substeps)

    def timed_loop():
        t = time.perf_counter()
        run = closed_loop()
        return time.perf_counter() - t, run.world.physics.seconds

    loops, replays = [], []
    for k in range(repeat):
        if k % 2 == 0:
            loops.append(timed_loop())
            replays.append(replay(model, threads, log, substeps, final))
        else:
            replays.append(replay(model, threads, log, substeps, final))
            loops.append(timed_loop())
    t_loop = min(t for t, _ in loops)
    t_replay = min(replays)
    pairs = [r / t for (t, _), r in zip(loops, replays, strict=True)]
    return {"physics_steps_total": total, "episodes": len(specs),
            "unstable_episodes": int(recorded.world.unstable.sum()),
            "closed_loop_s": t_loop, "bare_replay_s": t_replay,
            "closed_loop_steps_per_s": total / t_loop,
            "bare_replay_steps_per_s": total / t_replay,
            "ratio": float(np.median(pairs)), "ratio_pairs": pairs,
            "ratio_best_of": t_replay / t_loop,
            "physics_share_in_loop": float(np.median([p / t for t, p in loops]))}


def _rss_kb(field: str) -> int:
    """This process's VmRSS or VmHWM (peak) in kB (Linux)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise RuntimeError(f"/proc/self/status has no {field}")


def _reset_peak_rss() -> None:
    """VmHWM back to the current VmRSS (Linux: 5 > /proc/self/clear_refs)."""
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")


def growth_point(episodes: int, steps: int, terrain: str, threads: int, repeat: int) -> dict:
    """One row of the growth table, in this (fresh) process: the closed loop of `episodes`
    random poses against the bare replay of its controls (`loop_against_replay`), and the
    memory the closed loop held: its peak resident memory over what the process held before
    it, in a first run of its own (before any controls are recorded)."""
    overrides = {"experiments": {"recall": {"poses": episodes, "steps": steps}}}
    if terrain != "flat":
        overrides["world"] = {"terrain": {"kind": terrain}}
    config = config_from_mapping(_merge(_default_mapping(), overrides), "bench")
    run_config, memory, model, specs = recall_setup(config)
    # numba's compile and the first allocations, on a small batch
    run_episodes(run_config, specs[:2], memory, steps=1, nthread=threads, model=model)
    rss_before = _rss_kb("VmRSS")
    _reset_peak_rss()
    run = run_episodes(run_config, specs, memory, steps=steps, nthread=threads, model=model)
    peak = _rss_kb("VmHWM")
    del run
    row = loop_against_replay(run_config, memory, model, specs, steps, threads, repeat,
                              warm=False)
    return {**row, "terrain": terrain, "recall_steps": steps, "repeat": repeat,
            "peak_rss_mb": peak / 1024, "held_mb": (peak - rss_before) / 1024,
            "memory_per_episode_kb": (peak - rss_before) / len(specs),
            "load_average_1min": os.getloadavg()[0]}


def marginal_memory(rows: list[dict]) -> None:
    """Each row's memory per added episode: the growth of the held memory from the row
    before over the episodes added (the fixed part of a run cancels out)."""
    for before, row in itertools.pairwise(rows):
        row["marginal_memory_per_episode_kb"] = (
            (row["held_mb"] - before["held_mb"]) * 1024 / (row["episodes"] - before["episodes"]))


def growth_table(sizes: list[int], steps: int, terrain: str, threads: int) -> list[dict]:
    """`growth_point` at each size, each in a fresh process (so that one size's memory is
    not another's); pairs: 5 up to 100 episodes, 3 up to 1000, 1 beyond."""
    rows = []
    for n in sizes:
        repeat = 5 if n <= 100 else 3 if n <= 1000 else 1
        out = subprocess.run(
            [sys.executable, __file__, "--point", str(n), "--steps", str(steps), "--terrain",
             terrain, "--threads", str(threads), "--repeat", str(repeat)],
            capture_output=True, text=True, check=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(f"  {terrain:<12} B={n:<5} {row['closed_loop_steps_per_s']:>12,.0f} "
              f"{row['bare_replay_steps_per_s']:>12,.0f} {row['ratio']:>6.3f} "
              f"{row['physics_share_in_loop']:>6.3f} {row['peak_rss_mb']:>8.0f} MB "
              f"{row['memory_per_episode_kb']:>7.1f} kB/episode "
              f"(load {row['load_average_1min']:.1f})", flush=True)
    marginal_memory(rows)
    return rows


def startup_seconds(cmd: list[str], repeat: int) -> float:
    return best_of(lambda: subprocess.run(cmd, capture_output=True, check=True), repeat)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=100)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--threads", type=int, default=0)
    parser.add_argument("--serial", type=int, default=10)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--terrain", default="heightfield",
                        help="world.terrain.kind of the terrain case (none: skip it)")
    parser.add_argument("--json", default=None)
    parser.add_argument("--growth", default="10,100,1000,4000",
                        help="batch sizes of the growth table, comma-separated (none: skip)")
    parser.add_argument("--growth-steps", type=int, default=10)
    parser.add_argument("--growth-terrain", default="10,100,1000",
                        help="batch sizes of the terrain's growth table (none: skip)")
    parser.add_argument("--growth-terrain-steps", type=int, default=2)
    parser.add_argument("--point", type=int, default=0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.point:  # one row of the growth table, in its own process
        print(json.dumps(growth_point(args.point, args.steps, args.terrain,
                                      args.threads or default_threads(), args.repeat)))
        return 0

    config = default_config()
    config = config.model_copy(update={"experiments": config.experiments.model_copy(update={
        "recall": config.experiments.recall.model_copy(update={"poses": args.poses,
                                                                "steps": args.steps})})})
    run_config, memory, model, specs = recall_setup(config)
    threads = args.threads or default_threads()
    sim = run_config.simulation

    flat = loop_against_replay(run_config, memory, model, specs, args.steps, threads,
                               args.repeat)
    total = flat["physics_steps_total"]
    t_loop, t_replay = flat["closed_loop_s"], flat["bare_replay_s"]
    per_episode = total // len(specs)
    phase_steps = round(sim.phase_s / sim.timestep_s)
    t_bare_chunk = min(bare_batch(model, len(specs), threads, per_episode, sim.control_substeps)
                       for _ in range(args.repeat))
    t_bare_phase = min(bare_batch(model, len(specs), threads, per_episode, phase_steps)
                       for _ in range(args.repeat))

    def serial():
        for spec in specs[: args.serial]:
            robot = SimRobot(run_config, spec, model=model)
            run_loop(robot, memory, args.steps, sim.phase_s, spec.faults, robot.fault_rng)

    t_serial = best_of(serial, 1)
    serial_rate = per_episode * args.serial / t_serial

    python = sys.executable
    t_pass = startup_seconds([python, "-c", "pass"], 5)
    t_help = startup_seconds([python, "-m", "hexgait.cli", "--help"], 5)

    code = ("import numpy as np, time; t=time.perf_counter(); "
            "from hexgait.gait import associatron as a;"
            "M=a.learn(np.eye(4,dtype=np.int8)); a.recall(M, np.ones(4,dtype=np.int8));"
            "a.recall_batch(M, np.ones((2,4),dtype=np.int8)); "
            "a.nearest_pattern_batch(np.ones((2,4),dtype=np.int8), np.eye(4,dtype=np.int8));"
            "print(time.perf_counter()-t)")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cold = float(subprocess.run([python, "-c", code], env=env, capture_output=True,
                                    text=True, check=True).stdout)
        warm = min(float(subprocess.run([python, "-c", code], env=env, capture_output=True,
                                        text=True, check=True).stdout) for _ in range(3))

    terrain = {}
    if args.terrain != "none":
        t_config = config_from_mapping(_merge(_default_mapping(), {
            "world": {"terrain": {"kind": args.terrain}},
            "experiments": {"recall": {"poses": args.poses, "steps": args.steps}}}),
            "bench")
        t_run_config, t_memory, t_model, t_specs = recall_setup(t_config)
        t_row = loop_against_replay(t_run_config, t_memory, t_model, t_specs, args.steps,
                                    threads, args.repeat)
        terrain = {"terrain_kind": args.terrain,
                   "terrain_physics_steps_total": t_row["physics_steps_total"],
                   "terrain_closed_loop_steps_per_s": t_row["closed_loop_steps_per_s"],
                   "terrain_bare_batch_replay_steps_per_s": t_row["bare_replay_steps_per_s"],
                   "terrain_ratio_vs_bare_replay": t_row["ratio"],
                   "terrain_physics_share_in_loop": t_row["physics_share_in_loop"],
                   "terrain_unstable_episodes": t_row["unstable_episodes"]}

    growth, growth_terrain = [], []
    if args.growth != "none":
        sizes = [int(n) for n in args.growth.split(",")]
        print(f"growth table: {'':<16} {'closed loop':>12} {'bare replay':>12} {'ratio':>6} "
              f"{'in phys':>6} {'peak RSS':>11} {'held':>17}", flush=True)
        growth = growth_table(sizes, args.growth_steps, "flat", threads)
        if args.terrain != "none" and args.growth_terrain != "none":
            growth_terrain = growth_table([int(n) for n in args.growth_terrain.split(",")],
                                          args.growth_terrain_steps, args.terrain, threads)

    rate = total / t_loop
    results = {
        "episodes": len(specs), "recall_steps": args.steps, "threads": threads,
        "physics_steps_total": total,
        "closed_loop_steps_per_s": rate,
        "bare_batch_replay_steps_per_s": total / t_replay,
        "ratio_vs_bare_replay": flat["ratio"],
        "ratio_vs_bare_replay_pairs": flat["ratio_pairs"],
        "ratio_vs_bare_replay_best_of": flat["ratio_best_of"],
        "physics_share_in_loop": flat["physics_share_in_loop"],
        "unstable_episodes": flat["unstable_episodes"],
        "bare_batch_chunked_steps_per_s": total / t_bare_chunk,
        "bare_batch_per_phase_steps_per_s": total / t_bare_phase,
        "serial_python_steps_per_s": serial_rate,
        "ratio_vs_bare_chunked": rate / (total / t_bare_chunk),
        "ratio_vs_bare_per_phase": rate / (total / t_bare_phase),
        "ratio_vs_serial": rate / serial_rate,
        "python_startup_s": t_pass, "hexgait_help_s": t_help,
        "numba_first_call_cold_s": cold, "numba_first_call_warm_s": warm,
        **terrain,
        "growth": growth, "growth_terrain": growth_terrain,
        "load_average_1min_at_end": os.getloadavg()[0],
    }
    print(f"{len(specs)} episodes x {args.steps} recalls, {threads} thread(s), "
          f"{total:,} physics steps; {args.repeat} loop-replay pairs\n")
    print(f"{'what':<52} {'physics steps/s':>16} {'ratio':>7}")
    print(f"{'hexgait recall closed loop (batched)':<52} {rate:>16,.0f} {1:>7.2f}")
    print(f"{'bare Batch replaying the loop controls (same physics)':<52} "
          f"{results['bare_batch_replay_steps_per_s']:>16,.0f} {flat['ratio']:>7.3f}")
    for label, key in (("bare Batch standing at home, same chunks", "chunked"),
                       ("bare Batch standing at home, one call per phase", "per_phase")):
        r = results[f"bare_batch_{key}_steps_per_s"]
        print(f"{label:<52} {r:>16,.0f} {rate / r:>7.2f}")
    print(f"{'one episode at a time, Python loop':<52} {serial_rate:>16,.0f} "
          f"{rate / serial_rate:>7.2f}")
    if terrain:
        print(f"\non terrain {args.terrain} (world.terrain.kind, difficulty 0.5), "
              f"{terrain['terrain_physics_steps_total']:,} physics steps:")
        print(f"{'  closed loop (batched)':<52} "
              f"{terrain['terrain_closed_loop_steps_per_s']:>16,.0f} {1:>7.2f}")
        print(f"{'  bare Batch replaying the loop controls':<52} "
              f"{terrain['terrain_bare_batch_replay_steps_per_s']:>16,.0f} "
              f"{terrain['terrain_ratio_vs_bare_replay']:>7.2f}")
    print(f"\nshare of the closed loop's own time in its physics calls: flat "
          f"{flat['physics_share_in_loop']:.3f}"
          + (f", {args.terrain} {terrain['terrain_physics_share_in_loop']:.3f}" if terrain
             else ""))
    print("(ratio = closed loop / that line; against the replay, >= 0.97 on flat ground and "
          ">= 0.98 on terrain is the target; against the replay the median over back-to-back "
          "pairs, elsewhere the best of each)\n")
    print(f"start-up: python -c pass {t_pass * 1000:.0f} ms, hexgait --help {t_help * 1000:.0f} ms"
          f" ({t_help / t_pass:.1f}x)")
    print(f"numba recall kernels, first call: cold cache {cold:.2f} s, warm cache {warm:.2f} s")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
