"""Progress (docs/experiments.md, "Progress"): counted in episodes, moving inside a chunk that
runs here, with a time left from the first update, a compile phase of its own, and --quiet
printing only the result lines."""

from __future__ import annotations

import io

import pytest
from typer.testing import CliRunner

from hexgait.cli import app
from hexgait.config import load_config, with_overrides
from hexgait.study.experiments import grid_sweep as gridsweep

STEPS = 6


class Recorder:
    """A progress sink as the CLI's bar is one: called with finished episodes, told shares of
    the chunk in flight through `partial`."""

    def __init__(self):
        self.events: list[tuple[str, float]] = []

    def __call__(self, n: float) -> None:
        self.events.append(("done", n))

    def partial(self, n: float) -> None:
        self.events.append(("share", n))


def test_a_sweep_is_counted_in_episodes_and_moves_inside_each_chunk(tmp_path):
    base = with_overrides(load_config(None), {"simulation.recall_steps": STEPS})
    # 2 points x 3 seeds in chunks of 3: the bar that jumped 0/6, 3/6, 6/6
    plan = gridsweep.SweepPlan(base, gridsweep.parse_grid(["memory.learning=orthogonal,"
                                                           "correlation"]), 3, 3,
                               ("progress_m",))
    sink = Recorder()
    gridsweep.run_sweep(plan, tmp_path, progress=sink, echo=lambda _: None)
    done = [n for kind, n in sink.events if kind == "done"]
    assert done == [3, 3]  # each finished chunk's episodes, 6 in all: the plan's
    assert sum(n for _, n in sink.events) == pytest.approx(6.0)
    first = sink.events.index(("done", 3))
    shares = [n for _, n in sink.events[:first]]
    # one share a lockstep step (3 episodes / 6 steps), then taken back when the chunk ends
    assert shares[:STEPS] == pytest.approx([3 / STEPS] * (STEPS - 1) + [3 * 0.999 - 2.5])
    assert shares[-1] == pytest.approx(-sum(shares[:-1]))
    shown, finished = 0.0, 0
    for kind, n in sink.events:
        shown += n
        finished += n if kind == "done" else 0
        assert finished - 1e-9 <= shown < finished + 3  # a share never claims the chunk


def test_a_plain_function_is_told_only_finished_chunks(tmp_path):
    base = with_overrides(load_config(None), {"simulation.recall_steps": STEPS})
    plan = gridsweep.SweepPlan(base, gridsweep.parse_grid(["memory.learning=orthogonal"]),
                               4, 2, ("progress_m",))
    told = []
    gridsweep.run_sweep(plan, tmp_path, progress=told.append, echo=lambda _: None)
    assert told == [2, 2]


def _render(column, task) -> str:
    return column.render(task).plain


def test_the_bar_counts_finished_work_and_gives_a_time_left_after_one_update():
    from rich.console import Console
    from rich.progress import Progress

    from hexgait.cli.common import progress_columns

    _, _, count, left = progress_columns("episodes")
    bar = Progress(count, left, console=Console(file=io.StringIO()))
    task_id = bar.add_task("sweep", total=6)
    task = bar.tasks[0]
    assert _render(count, task) == "0/6 episodes" and _render(left, task) == "eta -:--:--"
    bar.advance(task_id, 2.7)  # two and a share of the third
    assert _render(count, task) == "2/6 episodes"
    bar.update(task_id, advance=0.9, finished=1.0)  # a sink's count: finished chunks only
    assert task.completed == pytest.approx(3.6) and _render(count, task) == "1/6 episodes"
    assert _render(left, task).startswith("eta 0:00:")  # one update is enough for a time left
    bar.update(task_id, completed=3, total=6, finished=3)
    task.start_time -= 30.0  # the first half took 30 s: the rest takes as long
    task._progress.clear()  # no recent samples: the whole run's rate
    assert _render(left, task) == "eta 0:00:30"


def test_the_compile_phase_comes_before_the_bar(monkeypatch):
    import rich.progress

    import hexgait.gait.associatron as associatron
    from hexgait.cli.common import progress

    order = []
    add_task = rich.progress.Progress.add_task

    def recording_add_task(self, description, *args, **kwargs):
        order.append(description)
        return add_task(self, description, *args, **kwargs)

    monkeypatch.setattr(rich.progress.Progress, "add_task", recording_add_task)
    monkeypatch.setattr(associatron, "compile_kernels", lambda: order.append("compiled"))
    with progress(4, False, "recall", "poses", compile_kernels=True) as advance:
        order.append("running")
        advance(4)
    assert order == ["compiling numba kernels...", "compiled", "recall", "running"]
    with progress(4, True, "recall", "poses", compile_kernels=True) as advance:
        assert advance is None  # --quiet: no bar, no status line


def test_compile_kernels_compiles_every_kernel():
    from hexgait.gait import associatron

    associatron.compile_kernels()
    kernels = [getattr(associatron, name) for name in dir(associatron)
               if name.startswith("_") and hasattr(getattr(associatron, name), "signatures")]
    public = {"_recall_once_kernel", "_recall_kernel", "_recall_batch_kernel", "_overlap_kernel"}
    assert public <= {k.__name__ for k in kernels}
    assert all(k.signatures for k in kernels if k.__name__ in public)


def test_benchmark_quiet_prints_only_its_result_lines(tmp_path):
    args = ["benchmark", "--quick", "--seeds", "1", "--terrain", "flat", "--fault", "none"]
    quiet = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "q"), "--quiet"])
    assert quiet.exit_code == 0, quiet.output
    lines = quiet.stdout.strip().splitlines()
    assert len(lines) == 3 and quiet.stderr == ""
    assert lines[0].startswith("report: ") and lines[0].endswith("benchmark.md")
    assert lines[1].startswith("benchmark: 3 episodes in ")
    assert lines[2].startswith("run folder: ")
    loud = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "l")])
    assert loud.exit_code == 0, loud.output
    loud_lines = loud.stdout.strip().splitlines()
    assert loud_lines[0].startswith("local: this process")  # where the chunks run
    assert "# Benchmark `default-quick`" in loud_lines  # the whole report
    assert len(loud_lines) > 20 and loud_lines[-2:][0].startswith("benchmark: 3 episodes")


def test_the_cli_sink_counts_finished_work_apart_from_shares(monkeypatch):
    import rich.progress

    from hexgait.cli.common import progress

    seen = {}

    def recording(method):
        def call(self, task_id, *args, **kwargs):
            method(self, task_id, *args, **kwargs)
            task = self._tasks[task_id]
            seen.update(completed=task.completed, finished=task.fields.get("finished", 0))
        return call

    for name in ("update", "advance"):
        monkeypatch.setattr(rich.progress.Progress, name,
                            recording(getattr(rich.progress.Progress, name)))
    with progress(6, False, "sweep", "episodes") as sink:
        sink.partial(1.5)  # the chunk in flight, half done
        assert seen == {"completed": 1.5, "finished": 0}
        sink.partial(-1.5)
        sink(3)  # the chunk written
        assert seen == {"completed": 3.0, "finished": 3.0}
