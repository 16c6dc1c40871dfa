"""No input makes a command print a Python traceback: random bytes as the config file of every
config-reading command give exit 2 and `error:` lines (or, for a file that happens to be a
valid config, a normal run); an exception no command expected is one line and exit 3."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from hexgait.cli import app

REPO = Path(__file__).resolve().parents[1]

yaml_ish = st.one_of(
    st.binary(max_size=300),
    st.text(alphabet=st.sampled_from(list("{}[]:,-&*!|>'\"#%@` \n\tab01.eE+~")),
            max_size=200).map(str.encode),
    st.sampled_from([b"seed: .nan\n", b"seed: true\n", b"start: {position: [.inf, 0]}\n",
                     b"simulation: {timestep_s: 1.0e-12}\n", b"a: &x [1]\nb: *x\n",
                     b"seed: 1\nseed: 2\n", b"\xff\xfe\x00", b"[" * 5000 + b"]" * 5000]),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(content=yaml_ish, command=st.sampled_from(["validate", "patterns", "simulate", "recall",
                                                  "sweep-sensor-errors", "run-robot"]))
def test_random_config_files_never_give_a_traceback(tmp_path, content, command):
    path = tmp_path / "config.yaml"
    path.write_bytes(content)
    runner = CliRunner()
    checked = runner.invoke(app, ["validate", str(path)])
    assert checked.exception is None or isinstance(checked.exception, SystemExit)
    if checked.exit_code == 0:
        return  # a valid config: the command would run an experiment, not under test here
    assert checked.exit_code == 2
    args = [command, str(path)]
    if command != "validate" and command != "patterns":
        args += ["--out", str(tmp_path / "results")]
    if command == "run-robot":
        args += ["--port", str(tmp_path / "no-such-port")]
    result = runner.invoke(app, args)
    assert isinstance(result.exception, SystemExit | None), result.exception
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert lines and all(line.startswith("error: ") for line in lines), result.output
    assert not (tmp_path / "results").exists()  # nothing written for a refused config


@pytest.mark.parametrize("debug", ["0", "1"])
def test_an_unexpected_exception_is_one_line_and_exit_3(tmp_path, debug):
    code = ("import sys, hexgait.study.experiments.simulate as e\n"
            "def boom(*a, **k):\n    raise ZeroDivisionError('a bug')\n"
            "e.simulate = boom\n"
            f"sys.argv = ['hexgait', 'simulate', '--out', {str(tmp_path)!r}]\n"
            "from hexgait.cli import main\nmain()\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=REPO, env={"HEXGAIT_DEBUG": debug, "PATH": "/usr/bin:/bin",
                                        "TMPDIR": str(tmp_path)})
    if debug == "1":
        assert out.returncode == 1 and "Traceback" in out.stderr
        return
    assert out.returncode == 3
    (line,) = out.stderr.strip().splitlines()
    assert line.startswith("error: internal error, ZeroDivisionError: a bug (traceback in ")
    saved = Path(line.split("traceback in ", 1)[1].split(";", 1)[0])
    assert saved.parent == tmp_path and "ZeroDivisionError" in saved.read_text()
