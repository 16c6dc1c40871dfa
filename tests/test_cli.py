"""The command line as a user runs it, and an independent NumPy check of
`hexgait patterns --json` (issue 2: properties (a)-(e) from the JSON alone)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HEXGAIT = [sys.executable, "-m", "hexgait.cli"]
REPO = Path(__file__).resolve().parents[1]


def run(*args, check=True):
    return subprocess.run([*HEXGAIT, *args], capture_output=True, text=True, check=check,
                          cwd=REPO)


def test_help_imports_no_heavy_modules():
    code = (
        "import sys\n"
        "sys.argv = ['hexgait', '--help']\n"
        "import hexgait.cli\n"
        "try:\n    hexgait.cli.main()\nexcept SystemExit:\n    pass\n"
        "heavy = [m for m in ('numba', 'mujoco', 'matplotlib', 'dask', 'distributed')\n"
        "         if m in sys.modules]\n"
        "print('HEAVY', heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "HEAVY []" in out.stdout
    assert "patterns" in out.stdout and "validate" in out.stdout


def test_patterns_text_shows_layout_patterns_and_demo():
    out = run("patterns").stdout
    assert "Pattern layout (24 elements, learning: orthogonal)" in out
    for name in ("F1", "F4", "T1", "T4"):
        assert f"\n  {name}  " in out
    assert "Rank of the stored set: 8 of 8; of the cue block: 8 of 8" in out
    assert "completed from the cue alone: 8 of 8" in out
    assert "cue F1" in out and "similarity 100%" in out


@pytest.fixture(scope="module")
def exported():
    return json.loads(run("patterns", "--json").stdout)


def _phi(u, tol):
    return np.where(u > tol, 1, np.where(u < -tol, -1, 0))


def _recall(M, x, tol, cap=50):
    for _ in range(cap):
        y = _phi(M @ x, tol)
        if np.array_equal(y, x):
            return y
        x = y
    return x


def test_json_shape(exported):
    assert [s["name"] for s in exported["layout"]] == ["current_angles", "touch", "distance",
                                                       "next_angles"]
    assert sum(s["size"] for s in exported["layout"]) == 24
    assert exported["learning"] == "orthogonal"
    assert np.asarray(exported["memory"]).shape == (24, 24)
    assert list(exported["patterns"]) == ["F1", "F2", "F3", "F4", "T1", "T2", "T3", "T4"]


def test_json_satisfies_a_to_e_with_plain_numpy(exported):
    M = np.asarray(exported["memory"], dtype=float)
    names = list(exported["patterns"])
    X = np.array([exported["patterns"][n] for n in names], dtype=float)
    tol = exported["tolerance"]
    sizes = {s["name"]: s["size"] for s in exported["layout"]}
    starts, pos = {}, 0
    for s in exported["layout"]:
        starts[s["name"]] = slice(pos, pos + s["size"])
        pos += s["size"]
    cur, nxt = slice(0, starts["next_angles"].start), starts["next_angles"]
    ang, dist = starts["current_angles"], starts["distance"]
    assert sizes["current_angles"] == sizes["next_angles"]

    # (a) full rank of the stored set and of the cue block
    assert np.linalg.matrix_rank(X) == 8
    assert np.linalg.matrix_rank(X[:, cur]) == 8
    # (b) every stored pattern is a fixed point
    for x in X:
        np.testing.assert_array_equal(_phi(M @ x, tol), x)
    # (c) the cue alone completes the next part
    def complete(c):
        x = np.zeros(24)
        x[cur] = c
        return _recall(M, x, tol)
    for x in X:
        np.testing.assert_array_equal(complete(x[cur])[nxt], x[nxt])

    # the next cue: recalled next angles, with the touch of the stored pose that has them
    def step(y, distance_code):
        hits = [x for x in X if np.array_equal(x[ang], y[nxt])]
        assert hits, "recalled next angles are not a stored pose"
        c = hits[0][cur].copy()
        c[dist] = distance_code
        return c

    def nearest(y):
        m = X @ y / 24
        return names[int(np.argmax(m))], m.max()

    # (d) the two cycles from recall alone
    for gait in (["F1", "F2", "F3", "F4"], ["T1", "T2", "T3", "T4"]):
        x0 = X[names.index(gait[0])]
        c, seen = x0[cur].copy(), []
        for _ in range(5):
            y = complete(c)
            name, sim = nearest(y)
            assert sim == 1.0
            seen.append(name)
            c = step(y, x0[dist])
        assert seen == [*gait, gait[0]]

    # (e) obstacle -> turning from each forward pose, clear -> forward from each turning pose
    def recalls_to_switch(start, other_gait_distance, own):
        c = X[names.index(start)][cur].copy()
        c[dist] = other_gait_distance
        for t in range(1, 9):
            y = complete(c)
            name, sim = nearest(y)
            if sim == 1.0 and name[0] != own:
                return t
            hits = [x for x in X if np.array_equal(x[ang], y[nxt])]
            if not hits:
                return None
            c = hits[0][cur].copy()
            c[dist] = other_gait_distance
        return None

    to_turn = [recalls_to_switch(n, X[names.index("T1")][dist], "F") for n in names[:4]]
    to_fwd = [recalls_to_switch(n, X[names.index("F1")][dist], "T") for n in names[4:]]
    assert to_turn == [4, 3, 2, 1]
    assert to_fwd == [1, 4, 3, 2]


def test_validate_accepts_shipped_config():
    out = run("validate", "configs/basic_motion.yaml")
    assert out.stdout.strip() == "configs/basic_motion.yaml: valid"


def test_version_and_shell_completion():
    out = run("--version")
    assert out.returncode == 0 and out.stdout.strip() == "hexgait 0.1.0"
    helped = run("--help")
    assert "--install-completion" in helped.stdout and "--show-completion" in helped.stdout


def test_example_configs_are_listed_and_printed():
    listed = run("config", "--example", "list")
    assert listed.returncode == 0
    names = listed.stdout.split()
    assert "basic_motion" in names and "robust/walsh63" in names
    assert not any(n.startswith("calibration") for n in names)
    shown = run("config", "--example", "basic_motion")
    assert shown.stdout == (REPO / "configs" / "basic_motion.yaml").read_text()
    bad = run("config", "--example", "nope", check=False)
    assert bad.returncode == 2 and "basic_motion" in bad.stderr
