"""Run folders keep their word: nothing is lost, nothing lies.

- `check` verifies every file against the SHA-256 its manifest recorded, and recomputes each
  claim from the data files (E1 from similarity.csv, E3/E4 from episodes.csv, itself
  recomputed from episodes/*.npz, and sweep.csv from episodes.csv); a malformed folder is one
  line and exit 2, a failure exit 1.
- `--resume` reports a bad manifest in one line, and runs again an episode file that does not
  match the hash recorded when it was written.
- No write follows a link out of the run folder.
- A property test tampers with small completed runs at random: check never passes them and
  never raises.
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hexgait.config import load_config
from hexgait.runs import (
    COMPLETED,
    FAILED,
    INCOMPLETE,
    MANIFEST,
    RunFolderError,
    atomic_write,
    create_exclusive,
    file_record,
    manifest_digest,
    open_run,
    read_manifest,
)
from hexgait.study.experiments.recall import run_recall
from hexgait.study.experiments.registry import check_run
from hexgait.study.experiments.sensor_sweep import run_sweep

REPO = Path(__file__).resolve().parents[1]
QUIET = {"echo": lambda *_: None}
TINY = ("simulation: {recall_steps: 16}\n"
        "experiments:\n"
        "  recall: {poses: 2, steps: 12}\n"
        "  sweep: {fault_models: [periodic], counts: [0, 6], intervals: [1, 8],\n"
        "          interval_count: 6, seeds: 1,\n"
        "          min_rank_correlation: 0.0, batch_episodes: 1}\n")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "tiny.yaml"
    path.write_text(TINY)
    return load_config(path)


@pytest.fixture(scope="module")
def runs(tiny, tmp_path_factory):
    """A completed sweep (3 conditions, one seed each) and recall (2 poses) whose claims pass,
    made once; tests work on copies."""
    out = tmp_path_factory.mktemp("runs")
    sweep = run_sweep(tiny, out, **QUIET)
    recall = run_recall(tiny, out, **QUIET)
    for run in (sweep, recall):
        assert check_run(run) == (0, []), check_run(run)
    return {"sweep": sweep, "recall": recall}


def _copy(run: Path, where: Path) -> Path:
    return Path(shutil.copytree(run, where / run.name, symlinks=True))


def _manifest(run: Path) -> dict:
    return json.loads((run / MANIFEST).read_text())


def _write_manifest(run: Path, manifest: dict, *, reseal: bool = False) -> None:
    """Rewrite the manifest; `reseal`: as a careful forger would, with a matching seal."""
    if reseal:
        manifest["manifest_sha256"] = manifest_digest(manifest)
    (run / MANIFEST).write_text(json.dumps(manifest))


def _forge(run: Path, *changed: str, **fields) -> None:
    """Record the current hashes of `changed` files (and `fields`) in the manifest and reseal
    it: only recomputing from the data can tell."""
    manifest = _manifest(run)
    for rel in changed:
        if (run / rel).exists():
            manifest["files"][rel] = file_record(run / rel)
        else:
            manifest["files"].pop(rel)
    manifest.update(fields)
    _write_manifest(run, manifest, reseal=True)


def _merged(base: dict, change: dict) -> dict:
    out = dict(base)
    for key, value in change.items():
        out[key] = (_merged(base[key], value) if isinstance(value, dict)
                    and isinstance(base.get(key), dict) else value)
    return out


def _one_line_each(lines: list[str]) -> bool:
    return bool(lines) and all(isinstance(x, str) and x and "\n" not in x for x in lines)


def _hexgait(*args, cwd=REPO):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-m", "hexgait.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=120)


# ---------------------------------------------------------------------------------------------
# 11. check verifies the files and recomputes the claims


def test_every_run_records_its_files(runs):
    for run in runs.values():
        manifest = read_manifest(run)
        files = manifest["files"]
        on_disk = sorted(p.relative_to(run).as_posix() for p in run.rglob("*")
                         if p.is_file() and p.name != MANIFEST)
        assert sorted(files) == on_disk
        for rel, rec in files.items():
            assert rec == file_record(run / rel)
        assert manifest["manifest_sha256"] == manifest_digest(manifest)
    assert "episodes.csv" in read_manifest(runs["sweep"])["files"]
    assert "episodes/periodic_k6_i8.npz" in read_manifest(runs["sweep"])["files"]


@pytest.mark.parametrize("how", ["truncate", "append", "delete"])
def test_check_fails_a_changed_sweep_csv(runs, tmp_path, how):
    run = _copy(runs["sweep"], tmp_path)
    data = (run / "episodes.csv").read_bytes()
    if how == "truncate":
        (run / "episodes.csv").write_bytes(data[: len(data) // 2])
    elif how == "append":
        (run / "episodes.csv").write_bytes(data + b"count,6,1,0,9.9,9.9,0,0,0,0.1\r\n")
    else:
        (run / "episodes.csv").unlink()
    code, lines = check_run(run)
    assert code == 1 and _one_line_each(lines)
    assert any("episodes.csv" in line for line in lines)


def test_check_fails_a_changed_episode_file(runs, tmp_path):
    run = _copy(runs["sweep"], tmp_path)
    npz = run / "episodes" / "periodic_k6_i8.npz"
    npz.write_bytes(npz.read_bytes()[:-100])
    code, lines = check_run(run)
    assert code == 1 and any("episodes/periodic_k6_i8.npz" in line for line in lines)


def _shift_deviation(run, name, row, delta):
    """Add `delta` to one row's mean_deviation_m in a CSV and forge the manifest's hashes."""
    rows = list(csv.DictReader((run / name).open(newline="")))
    rows[row]["mean_deviation_m"] = str(float(rows[row]["mean_deviation_m"]) + delta)
    with (run / name).open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    _forge(run, name)


def test_sweep_csv_edited_with_forged_hashes_is_caught_by_recomputing(runs, tmp_path):
    """The manifest's hashes updated to match an edited episodes.csv: the rows recomputed from
    the episodes disagree."""
    run = _copy(runs["sweep"], tmp_path)
    _shift_deviation(run, "episodes.csv", -1, 0.5)
    code, lines = check_run(run)
    assert code == 1 and _one_line_each(lines)
    assert lines[0].startswith("FAIL: claims not recomputed: episodes.csv: line")


def test_truncated_sweep_csv_with_forged_hashes_is_caught(runs, tmp_path):
    run = _copy(runs["sweep"], tmp_path)
    lines_ = (run / "episodes.csv").read_text().splitlines(keepends=True)
    (run / "episodes.csv").write_text("".join(lines_[:-1]))
    _forge(run, "episodes.csv")
    code, lines = check_run(run)
    assert code == 1 and "episodes.csv: 3 rows, episodes/*.npz give 4" in lines[0]


def test_deleted_episode_with_forged_hashes_is_caught(runs, tmp_path):
    run = _copy(runs["sweep"], tmp_path)
    (run / "episodes" / "periodic_k6_i8.npz").unlink()
    _forge(run, "episodes/periodic_k6_i8.npz")
    code, lines = check_run(run)
    assert code == 1 and "episodes/: 1 of the config's 4 episodes are missing" in lines[0]


def test_a_claim_forced_to_pass_is_recomputed_from_the_data(runs, tmp_path):
    """similarity.csv says pose 1 never stays at 100 %; the manifest still says PASS."""
    run = _copy(runs["recall"], tmp_path)
    rows = list(csv.DictReader((run / "similarity.csv").open(newline="")))
    rows[-1]["similarity"] = "0.500000"  # pose 1, last step
    with (run / "similarity.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    _forge(run, "similarity.csv")
    assert _manifest(run)["claims"][0]["pass"] is True
    code, lines = check_run(run)
    assert code == 1
    # the edited rows are not the ones their chunk wrote (docs/engine.md) ...
    assert lines[0] == ("FAIL: similarity.csv: the rows of chunk 0 are not the ones it wrote "
                        "(edited after the chunk finished)")
    # ... and the claim recomputed from them fails, against the manifest's PASS
    claim = [line for line in lines
             if line.startswith("FAIL: every pose reaches 100 % similarity within 10 steps")]
    assert claim and "recomputed from similarity.csv" in claim[0]
    assert any("the manifest says PASS, similarity.csv gives FAIL" in line for line in lines)


def test_claims_cannot_be_removed_or_altered(runs, tmp_path):
    for kind, run in runs.items():
        base = _copy(run, tmp_path / kind / "empty")
        _forge(base, claims=[])
        code, lines = check_run(base)
        assert code == 1 and all("missing from the manifest's claims" in x for x in lines)
        assert len(lines) == (2 if kind == "sweep" else 1)

        extra = _copy(run, tmp_path / kind / "extra")
        claims = _manifest(extra)["claims"]
        _forge(extra, claims=[*claims, {**claims[0], "name": "walks on water"}])
        code, lines = check_run(extra)
        assert code == 1 and lines == ["FAIL: walks on water: a claim in the manifest that this "
                                       "command does not make"]

        value = _copy(run, tmp_path / kind / "value")
        claims = _manifest(value)["claims"]
        claims[0]["value"] = claims[0]["value"] + 0.25
        _forge(value, claims=claims)
        code, lines = check_run(value)
        assert code == 1 and "the manifest's value is" in lines[0]


def test_editing_the_manifest_breaks_its_seal(runs, tmp_path):
    run = _copy(runs["recall"], tmp_path)
    manifest = _manifest(run)
    manifest["argv"] = ["hexgait", "something", "else"]
    _write_manifest(run, manifest)
    code, lines = check_run(run)
    assert code == 1 and lines == [f"FAIL: {run / MANIFEST}: edited after the run ended (its "
                                   "content does not match its manifest_sha256)"]


def test_extra_files_and_links_in_a_run_folder_fail(runs, tmp_path):
    run = _copy(runs["recall"], tmp_path)
    (run / "notes.txt").write_text("planted")
    outside = tmp_path / "outside.csv"
    outside.write_text("x")
    (run / "poses.csv").unlink()
    (run / "poses.csv").symlink_to(outside)
    code, lines = check_run(run)
    assert code == 1 and _one_line_each(lines)
    assert any(x.startswith("FAIL: notes.txt: in the run folder but not among") for x in lines)
    assert any(x.startswith("FAIL: poses.csv: listed in the manifest but missing") for x in lines)
    assert any(x.startswith("FAIL: poses.csv: a symbolic link") for x in lines)


@pytest.mark.parametrize(("content", "expect"), [
    (b"\xff\xfe{}", "not UTF-8 text (byte 0)"),
    (b"{\"command\": ", "not JSON (line 1"),
    (b"[1, 2]", "not a JSON object (found list)"),
    (b"{\"status\": \"COMPLETED\"}", "'command' is missing or not a string"),
    (b"[" * 100000, "not usable JSON (RecursionError)"),
])
def test_an_unreadable_manifest_is_one_line_exit_2(runs, tmp_path, content, expect):
    run = _copy(runs["recall"], tmp_path)
    (run / MANIFEST).write_bytes(content)
    code, lines = check_run(run)
    assert code == 2 and len(lines) == 1 and expect in lines[0]
    assert str(run / MANIFEST) in lines[0]


@pytest.mark.parametrize(("key", "value", "expect"), [
    ("claims", None, "'claims' is missing or not a list"),
    ("claims", "all good", "'claims' is missing or not a list"),
    ("claims", [{"name": "x", "value": 1.0}], "claims[0] is not a claim"),
    ("claims", [{"name": "x", "value": "1", "threshold": 1, "pass": True}],
     "claims[0] is not a claim"),
    ("files", None, "'files' is missing or not a mapping"),
    ("files", {"../../etc/passwd": {"sha256": "0" * 64, "bytes": 1}},
     "not a path inside the run folder"),
    ("files", {"poses.csv": {"sha256": "zz", "bytes": 1}}, "entry 'poses.csv' is not"),
    ("manifest_sha256", None, "'manifest_sha256' is missing"),
    ("config", "default", "'config' is missing or not a mapping"),
    ("config", {"seed": "zero"}, "manifest.json: seed:"),
    ("config", {"experiments": {"recall": {"poses": 0}}}, "experiments.recall.poses"),
    ("status", 3, "'status' is missing or not a string"),
])
def test_a_malformed_manifest_is_one_line_exit_2(runs, tmp_path, key, value, expect):
    run = _copy(runs["recall"], tmp_path)
    manifest = _manifest(run)
    manifest[key] = (_merged(manifest[key], value) if isinstance(value, dict) and key == "config"
                     else value)
    _write_manifest(run, manifest, reseal=key != "manifest_sha256")
    code, lines = check_run(run)
    assert code == 2 and len(lines) == 1 and expect in lines[0], lines
    del manifest[key]
    _write_manifest(run, manifest, reseal=key != "manifest_sha256")
    code, lines = check_run(run)
    assert code == 2 and len(lines) == 1, lines


def test_cli_check_malformed_manifest_no_traceback(runs, tmp_path):
    run = _copy(runs["recall"], tmp_path)
    (run / MANIFEST).write_bytes(b"\x80not utf-8")
    out = _hexgait("check", str(run))
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.strip().count("\n") == 0 and "not UTF-8" in out.stderr
    good = _copy(runs["sweep"], tmp_path)
    out = _hexgait("check", str(good))
    assert out.returncode == 0 and "every file and every claim verified" in out.stdout


def test_a_run_not_completed_fails_in_one_line(runs, tmp_path):
    for status in (FAILED, INCOMPLETE, "RUNNING", "SOMETHING NEW"):
        run = _copy(runs["recall"], tmp_path / status.replace(" ", "_"))
        manifest = _manifest(run)
        manifest["status"] = status
        _write_manifest(run, manifest, reseal=True)
        code, lines = check_run(run)
        assert code == 1 and lines == [f"{run}: run status is {status}, not COMPLETED"]


def test_a_status_the_run_sets_itself_is_kept_and_sealed(tiny, tmp_path):
    """A command (run-robot whose disarm was not confirmed, say) that marks its own run FAILED
    keeps that status; every command's files are sealed by open_run."""
    with open_run(tmp_path, "run-robot", tiny) as run:
        with atomic_write(run.path / "frames.csv") as f:
            f.write("t,frame\n")
        run.update(status=FAILED, error="disarm not confirmed")
    manifest = read_manifest(run.path)
    assert manifest["status"] == FAILED and manifest["error"] == "disarm not confirmed"
    assert manifest["files"] == {"frames.csv": file_record(run.path / "frames.csv")}
    assert check_run(run.path) == (1, [f"{run.path}: run status is FAILED, not COMPLETED"])

    with open_run(tmp_path, "virtual-robot", tiny) as run:
        (run.path / "path.csv").write_text("t,x,y,yaw\n")
    assert check_run(run.path) == (0, [])
    (run.path / "path.csv").write_text("t,x,y,yaw\n0,0,0,0\n")
    code, lines = check_run(run.path)
    assert code == 1 and lines[0].startswith("FAIL: path.csv: changed since the run ended")


def test_hardware_sessions_go_through_open_run():
    import hexgait.cli.robot as robot_cli
    import hexgait.hardware.session as session

    assert session.open_run is open_run  # so run-robot folders are sealed like every other
    assert "open_run(out, \"virtual-robot\"" in Path(robot_cli.__file__).read_text()


def test_simulate_and_compare_runs_are_sealed_and_verified(tmp_path):
    from hexgait.study.experiments.compare import compare
    from hexgait.study.experiments.simulate import simulate

    cfg_path = tmp_path / "c.yaml"
    cfg_path.write_text("simulation: {recall_steps: 4}\n")
    sim = simulate(load_config(cfg_path), tmp_path / "r", **QUIET)
    assert {"trajectory.csv", "path.csv", "trajectory.png"} <= set(read_manifest(sim)["files"])
    assert check_run(sim) == (0, [])
    path = np.loadtxt(sim / "path.csv", delimiter=",", skiprows=1)
    measured = tmp_path / "measured.csv"
    np.savetxt(measured, path[path[:, 0] >= 0][:, :3], delimiter=",", header="t,x,y",
               comments="")
    cmp_run = compare(sim, measured, tmp_path / "r", **QUIET)
    assert "distances.csv" in read_manifest(cmp_run)["files"]
    assert check_run(cmp_run) == (0, [])
    (sim / "trajectory.csv").write_text("")
    assert check_run(sim)[0] == 1


# ---------------------------------------------------------------------------------------------
# 12. --resume: one-line errors; damaged episodes run again


def _interrupted(run: Path, where: Path, **changes) -> Path:
    """A copy of a completed sweep as an interrupted one (status INCOMPLETE)."""
    copy = _copy(run, where)
    manifest = _manifest(copy)
    manifest.update(status=INCOMPLETE, **changes)
    _write_manifest(copy, manifest)
    return copy


@pytest.mark.parametrize(("config", "expect"), [
    ({"seed": "zero"}, "manifest.json: seed:"),
    ({"simulation": {"recall_steps": -1}}, "manifest.json: simulation.recall_steps:"),
    ("default", "'config' is missing or not a mapping"),
    (None, "'config' is missing or not a mapping"),
    ("DELETE", "'config' is missing or not a mapping"),
])
def test_resume_with_a_bad_config_in_the_manifest_is_one_line(runs, tmp_path, config, expect):
    run = _interrupted(runs["sweep"], tmp_path)
    manifest = _manifest(run)
    if config == "DELETE":
        del manifest["config"]
    else:
        manifest["config"] = (_merged(manifest["config"], config) if isinstance(config, dict)
                              else config)
    _write_manifest(run, manifest)
    out = _hexgait("sweep-sensor-errors", "--resume", str(run), "--quiet")
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    assert out.stderr.strip().count("\n") == 0 and expect in out.stderr
    assert str(run / MANIFEST) in out.stderr


def test_resume_with_an_explicit_config_and_a_bad_manifest_config(runs, tiny, tmp_path):
    run = _interrupted(runs["sweep"], tmp_path)
    _write_manifest(run, {**_manifest(run), "config": _merged(_manifest(run)["config"],
                                                              {"seed": "zero"})})
    with pytest.raises(RunFolderError) as info:
        run_sweep(tiny, resume=run, **QUIET)
    assert "\n" not in str(info.value) and "seed" in str(info.value)


@pytest.mark.parametrize(("key", "value"), [("physics_steps", "many"), ("resumed", 5),
                                            ("wall_seconds", None)])
def test_resume_with_a_bad_counter_is_one_line(runs, tiny, tmp_path, key, value):
    run = _interrupted(runs["sweep"], tmp_path, **{key: value})
    with pytest.raises(RunFolderError) as info:
        run_sweep(tiny, resume=run, **QUIET)
    assert "\n" not in str(info.value) and f"'{key}'" in str(info.value)
    assert _manifest(run)["status"] == INCOMPLETE  # nothing was touched


def test_resume_non_utf8_manifest_is_one_line(runs, tmp_path):
    run = _interrupted(runs["sweep"], tmp_path)
    (run / MANIFEST).write_bytes(b"\xff" + (run / MANIFEST).read_bytes())
    out = _hexgait("sweep-sensor-errors", "--resume", str(run), "--quiet")
    assert out.returncode == 2 and "not UTF-8" in out.stderr and "Traceback" not in out.stderr


@pytest.mark.parametrize("damage", ["truncate", "unrecorded", "other-condition"])
def test_resume_runs_a_damaged_episode_file_again(runs, tiny, tmp_path, damage):
    run = _interrupted(runs["sweep"], tmp_path)
    npz = run / "episodes" / "periodic_k6_i8.npz"
    if damage == "truncate":
        npz.write_bytes(npz.read_bytes()[:200])  # np.load: BadZipFile
    elif damage == "unrecorded":
        manifest = _manifest(run)  # the record of the chunk that wrote it is lost
        manifest["engine"]["chunks"] = [c for c in manifest["engine"]["chunks"]
                                        if "episodes/periodic_k6_i8.npz" not in c["files"]]
        _write_manifest(run, manifest)
    else:  # a whole, loadable file, but not the one this condition wrote
        shutil.copy(run / "episodes" / "periodic_k6_i1.npz", npz)
    said = []
    run_sweep(tiny, resume=run, echo=said.append)
    if damage != "unrecorded":
        assert any(x.startswith("resume: episodes/periodic_k6_i8.npz: ")
                   and "runs again" in x for x in said), said
    assert not any("none_k0_i1" in x or "periodic_k6_i1.npz:" in x for x in said)
    manifest = read_manifest(run)
    assert manifest["status"] == COMPLETED
    assert (run / "episodes.csv").read_bytes() == (runs["sweep"] / "episodes.csv").read_bytes()
    assert npz.read_bytes() == (runs["sweep"] / "episodes" / "periodic_k6_i8.npz").read_bytes()
    assert manifest["claims"] == read_manifest(runs["sweep"])["claims"]
    assert check_run(run) == (0, [])


# ---------------------------------------------------------------------------------------------
# 13. nothing follows a link out of the run folder


def test_planted_links_are_not_followed_by_resume(runs, tiny, tmp_path):
    run = _interrupted(runs["sweep"], tmp_path / "runs")
    (run / "episodes" / "periodic_k6_i8.npz").unlink()  # one condition left to run
    victims = {}
    for name in ("sweep.tmp", "manifest.json.tmp", "episodes/periodic_k6_i8.tmp.npz",
                 "episodes.csv",
                 "deviation_periodic_count.png", "episodes/periodic_k6_i8.npz"):
        victim = tmp_path / f"victim-{name.replace('/', '_')}"
        victim.write_text("precious")
        target = run / name
        if target.exists():
            target.unlink()
        target.symlink_to(victim)
        victims[name] = victim
    run_sweep(tiny, resume=run, **QUIET)
    for victim in victims.values():
        assert victim.read_text() == "precious"
    manifest = read_manifest(run)
    assert manifest["status"] == COMPLETED
    assert set(victims) <= set(manifest["removed_at_resume"])
    assert not [p for p in run.rglob("*") if p.is_symlink()]
    assert (run / "episodes.csv").read_bytes() == (runs["sweep"] / "episodes.csv").read_bytes()
    assert check_run(run) == (0, [])


def test_a_linked_episodes_folder_is_replaced_not_written_through(runs, tiny, tmp_path):
    run = _interrupted(runs["sweep"], tmp_path / "runs")
    outside = tmp_path / "elsewhere"
    shutil.move(run / "episodes", outside)
    (run / "episodes").symlink_to(outside)
    before = {p.name: p.read_bytes() for p in outside.iterdir()}
    run_sweep(tiny, resume=run, **QUIET)
    assert {p.name: p.read_bytes() for p in outside.iterdir()} == before
    assert (run / "episodes").is_dir() and not (run / "episodes").is_symlink()
    assert check_run(run) == (0, [])


def test_atomic_write_replaces_a_link_and_create_exclusive_refuses_one(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("precious")
    (tmp_path / "out.csv").symlink_to(victim)
    with atomic_write(tmp_path / "out.csv") as f:
        f.write("new")
    assert victim.read_text() == "precious"
    assert not (tmp_path / "out.csv").is_symlink()
    assert (tmp_path / "out.csv").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv", "victim"]  # no temp left
    (tmp_path / "rows.csv").symlink_to(victim)
    with pytest.raises(FileExistsError):
        create_exclusive(tmp_path / "rows.csv")
    assert victim.read_text() == "precious"
    with pytest.raises(RuntimeError), atomic_write(tmp_path / "half.csv") as f:
        f.write("half")
        raise RuntimeError
    assert not (tmp_path / "half.csv").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv", "rows.csv", "victim"]


# ---------------------------------------------------------------------------------------------
# The whole class: random tampering never passes check and never raises


def _flip(data: bytes, pos: int, mask: int) -> bytes:
    pos %= len(data)
    return data[:pos] + bytes([data[pos] ^ mask]) + data[pos + 1:]


_json = st.recursive(st.none() | st.booleans() | st.integers(-5, 5) | st.floats(-2, 2)
                     | st.text(max_size=5), lambda inner: st.lists(inner, max_size=3)
                     | st.dictionaries(st.text(max_size=4), inner, max_size=3), max_leaves=6)

_tamper = st.one_of(
    st.tuples(st.just("truncate"), st.integers(0, 10**6), st.integers(0, 10**6)),
    st.tuples(st.just("append"), st.integers(0, 10**6), st.binary(min_size=1, max_size=8)),
    st.tuples(st.just("flip"), st.integers(0, 10**6), st.integers(0, 10**6),
              st.integers(1, 255)),
    st.tuples(st.just("delete"), st.integers(0, 10**6)),
    st.tuples(st.just("set-key"), st.integers(0, 10**6), _json),
    st.tuples(st.just("del-key"), st.integers(0, 10**6)),
    st.tuples(st.just("set-nested"), st.sampled_from([
        ("claims", 0, "pass"), ("claims", 0, "value"), ("claims", 0, "name"),
        ("config", "seed"), ("config", "experiments"), ("files",), ("claims", 0)]), _json),
    st.tuples(st.just("manifest-bytes"), st.binary(max_size=64)),
    st.tuples(st.just("link"), st.integers(0, 10**6), st.booleans()),
)


def _apply(run: Path, outside: Path, op: tuple) -> None:
    files = sorted(p for p in run.rglob("*") if p.is_file() and not p.is_symlink())
    kind = op[0]
    if kind in ("truncate", "append", "flip", "delete"):
        if not files:
            return
        path = files[op[1] % len(files)]
        data = path.read_bytes()
        if kind == "truncate" and data:
            path.write_bytes(data[: op[2] % len(data)])
        elif kind == "append":
            path.write_bytes(data + op[2])
        elif kind == "flip" and data:
            path.write_bytes(_flip(data, op[2], op[3]))
        elif kind == "delete":
            path.unlink()
        return
    if kind == "link":
        if op[2] and files:  # replace a file by a link to a file outside
            target = files[op[1] % len(files)]
            target.unlink()
        else:  # a new link beside the files
            target = run / f"planted-{op[1]}.tmp"
        if not target.is_symlink():
            target.symlink_to(outside)
        return
    if kind == "manifest-bytes":
        if (run / MANIFEST).exists() and (run / MANIFEST).read_bytes() != op[1]:
            (run / MANIFEST).unlink()
            (run / MANIFEST).write_bytes(op[1])
        return
    try:
        manifest = json.loads((run / MANIFEST).read_text())
    except (OSError, ValueError):
        return
    if not isinstance(manifest, dict) or not manifest:
        return
    keys = sorted(manifest)
    if kind == "set-key":
        key = keys[op[1] % len(keys)]
        if json.dumps(manifest[key]) == json.dumps(op[2]):
            return
        manifest[key] = op[2]
    elif kind == "del-key":
        del manifest[keys[op[1] % len(keys)]]
    else:  # set-nested
        *where, last = op[1]
        node = manifest
        try:
            for step in where:
                node = node[step]
            if json.dumps(node[last]) == json.dumps(op[2]):
                return
            node[last] = op[2]
        except (KeyError, IndexError, TypeError):
            return
    (run / MANIFEST).unlink()
    (run / MANIFEST).write_text(json.dumps(manifest))


def _changed(a: Path, b: Path) -> bool:
    """Whether folder b differs from a in any file (bytes), name or link."""
    def listing(root: Path) -> dict[str, bytes | str]:
        out: dict[str, bytes | str] = {}
        for p in root.rglob("*"):
            rel = p.relative_to(root).as_posix()
            if p.is_symlink():
                out[rel] = "link"
            elif p.is_file():
                out[rel] = p.read_bytes()
        return out
    return listing(a) != listing(b)


def _reformatted_only(original: Path, run: Path) -> bool:
    """Only the manifest's whitespace changed (the same JSON content): nothing to detect."""
    try:
        same = json.loads((run / MANIFEST).read_text()) == json.loads(
            (original / MANIFEST).read_text())
    except (OSError, ValueError):
        return False
    rest = [p for p in run.rglob("*") if p.name != MANIFEST]
    return same and not _changed_except_manifest(original, run, rest)


def _changed_except_manifest(original: Path, run: Path, rest: list[Path]) -> bool:
    names = {p.relative_to(run).as_posix() for p in rest}
    orig = {p.relative_to(original).as_posix() for p in original.rglob("*") if p.name != MANIFEST}
    if names != orig:
        return True
    return any((run / n).is_symlink() or ((run / n).is_file()
               and (run / n).read_bytes() != (original / n).read_bytes()) for n in names)


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(which=st.sampled_from(["sweep", "recall"]),
       ops=st.lists(_tamper, min_size=1, max_size=3))
def test_tampering_never_passes_check_and_never_raises(runs, which, ops):
    original = runs[which]
    with tempfile.TemporaryDirectory() as where:
        where = Path(where)
        outside = where / "outside.txt"
        outside.write_text("outside the run folder")
        run = _copy(original, where)
        untouched = _copy(original, where / "untouched")
        for op in ops:
            _apply(run, outside, op)
        code, lines = check_run(run)
        assert outside.read_text() == "outside the run folder"
        assert isinstance(lines, list) and all("\n" not in x for x in lines)
        assert not any("cannot be checked" in x for x in lines), lines  # no unforeseen error
        if not _changed(original, run) or _reformatted_only(original, run):
            assert (code, lines) == (0, [])
        else:
            assert code in (1, 2) and _one_line_each(lines), (ops, code, lines)
            if code == 2:
                assert len(lines) == 1
        assert check_run(untouched) == (0, [])


def test_condition_table_edited_with_forged_hashes_is_caught(runs, tmp_path):
    """sweep.csv (n, mean, sd, t interval, distinct outcomes per condition) must be the
    statistics of episodes.csv."""
    run = _copy(runs["sweep"], tmp_path)
    _shift_deviation(run, "sweep.csv", 1, 0.25)
    code, lines = check_run(run)
    assert code == 1 and _one_line_each(lines)
    assert lines[0].startswith("FAIL: claims not recomputed: sweep.csv: line 3 differs")
