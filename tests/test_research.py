"""`hexgait robustness` and `hexgait noise-table` (docs/robustness.md, docs/noise_table.md) as a
user runs them: small runs whose claims are recomputed here, independently, from the CSV
files; `hexgait check` verifies the folders and catches an edited number; bad options are one
line and exit 2. Episodes are shortened (`--set simulation.recall_steps=20`) to keep each test
short: the numbers are the mechanism's, not the docs'."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from hexgait.cli import app
from hexgait.runs import FILES, SEAL, file_record, manifest_digest

ROOT = Path(__file__).resolve().parents[1]
WALSH63 = str(ROOT / "configs" / "robust" / "walsh63.yaml")
SHORT = ["--set", "simulation.recall_steps=20"]


def _invoke(*args: str):
    return CliRunner().invoke(app, list(args))


def _run_folder(parent: Path, command: str) -> Path:
    (folder,) = parent.glob(f"{command}-*")
    return folder


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def _claims(folder: Path) -> dict[str, dict]:
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["status"] == "COMPLETED"
    return {c["name"]: c for c in manifest["claims"]}


def _edit(folder: Path, name: str, change, reseal: bool) -> None:
    """Change one value of a data CSV; `reseal`: also record the new file in the manifest
    and seal it again, as someone covering their tracks would (so only the recomputed
    claims can tell)."""
    path = folder / name
    rows = _rows(path)
    change(rows)
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    if reseal:
        manifest = json.loads((folder / "manifest.json").read_text())
        manifest[FILES][name] = file_record(path)
        manifest.pop(SEAL)
        manifest[SEAL] = manifest_digest(manifest)
        (folder / "manifest.json").write_text(json.dumps(manifest, indent=2))


def _by(rows: list[dict[str, str]], key: str) -> dict[str, list[dict[str, str]]]:
    out: dict[str, list[dict[str, str]]] = {}
    for r in rows:
        out.setdefault(r[key], []).append(r)
    return out


def _failing_lines(output: str) -> list[str]:
    return [line for line in output.splitlines() if line.startswith("FAIL")]


def _missed_lines(output: str) -> list[str]:
    return [line for line in output.splitlines() if line.startswith("target not met: ")]


@pytest.fixture(scope="module")
def walking_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("robustness")
    done = _invoke("robustness", WALSH63, "--targets", "1", "--seeds", "1", "--quick", *SHORT,
                   "--out", str(out), "--quiet")
    assert done.exit_code == 0, done.output
    return _run_folder(out, "robustness")


def test_robustness_target_1_claims_are_the_csv_numbers(walking_run):
    rows = _rows(walking_run / "episodes.csv")
    box = _by([r for r in rows if r["world"] == "box"], "condition")
    opened = _by([r for r in rows if r["world"] == "open"], "condition")
    # --quick: k = 0..6, 3 fixed pairs, random timing at 5 intervals; open ground k = 0..2
    assert len(box) == 7 + 3 + 5 and len(opened) == 3 and len(rows) == 18
    assert {r["seed"] for r in rows} == {"0"}

    def progress(group):
        return float(np.mean([float(r["progress_m"]) for r in group]))

    ref = progress(box["k=0"])
    ratio = {label: progress(group) / ref for label, group in box.items()}
    pairs = [label for label in box if label.startswith("pair ")]
    want = {
        "falls": sum(int(r["fell"]) for r in rows if r["world"] == "box"),
        "k <= 2": min(ratio[label] for label in ["k=1", "k=2", *pairs]),
        "k <= 4": min(ratio[f"k={k}"] for k in range(5)),
        "open": max(float(np.mean([float(r["turn_fraction"]) for r in g]))
                    for g in opened.values()),
    }
    claims = _claims(walking_run)
    assert len(claims) == 4 and {c["target"] for c in claims.values()} == {1}
    got = {key: next(c for name, c in claims.items() if key in name)
           for key in ("falls", "k <= 2", "k <= 4", "open")}
    for key, value in want.items():
        assert got[key]["value"] == pytest.approx(value, rel=1e-12, abs=1e-12), key
    assert [got[key]["threshold"] for key in got] == [0, 0.7, 0.4, 0.1]
    assert got["falls"]["pass"] is (want["falls"] == 0)
    assert got["k <= 2"]["pass"] is (want["k <= 2"] >= 0.7)
    assert got["k <= 4"]["pass"] is (want["k <= 4"] >= 0.4)
    assert got["open"]["pass"] is (want["open"] < 0.1)
    table = (walking_run / "robustness.md").read_text()
    assert f"worst k <= 2: {want['k <= 2']:.2f}" in table and "| 3 start poses ok |" in table


def test_check_verifies_the_folder_and_catches_an_edited_number(walking_run, tmp_path):
    claims = _claims(walking_run)
    checked = _invoke("check", str(walking_run))
    # verified, whether or not the targets are met: a missed target is a note, not a failure
    assert checked.exit_code == 0, checked.output
    assert "every file and every claim verified" in checked.output
    assert _failing_lines(checked.output) == []
    assert len(_missed_lines(checked.output)) == sum(not c["pass"] for c in claims.values())
    for reseal in (False, True):
        copy = tmp_path / f"copy-{reseal}"
        shutil.copytree(walking_run, copy)

        def halve_a_pair(rows):
            row = next(r for r in rows if r["condition"].startswith("pair "))
            row["progress_m"] = repr(float(row["progress_m"]) / 2)

        _edit(copy, "episodes.csv", halve_a_pair, reseal)
        bad = _invoke("check", str(copy))
        assert bad.exit_code == 1, bad.output
        if reseal:  # the files are as recorded: the recomputed claim tells
            assert "worst progress / fault-free, k <= 2" in bad.output
            assert "episodes.csv gives" in bad.output
        else:
            assert "episodes.csv is not as the run wrote it" in bad.output


def test_robustness_target_3_counts_and_its_failing_claim(tmp_path):
    done = _invoke("robustness", "--targets", "3", "--seeds", "1", *SHORT, "--out",
                   str(tmp_path), "--quiet")
    assert done.exit_code == 0, done.output
    folder = _run_folder(tmp_path, "robustness")
    rows = _rows(folder / "episodes.csv")
    starts = _by(rows, "start_pose")
    assert list(starts) == ["home", "F1", "F2", "F3", "F4", "T1", "T2", "T3", "T4"]
    assert all(r["world"] == "start" and r["deviation_m"] == "" for r in rows)
    ok = sum(all(r["turned"] == "1" and r["collided"] == "0" and r["fell"] == "0" for r in g)
             for g in starts.values())
    (claim,) = _claims(folder).values()
    assert claim["target"] == 3 and (claim["value"], claim["threshold"]) == (ok, 9)
    assert claim["pass"] is (ok == 9)
    assert f"| 3 selects from anywhere | {ok}/9 start poses" in (folder /
                                                                 "robustness.md").read_text()
    checked = _invoke("check", str(folder))
    assert checked.exit_code == 0, checked.output
    # a missed target is said in one line, and nothing fails
    assert _missed_lines(checked.output) == ([] if ok == 9 else [
        f"target not met: {claim['name']}: measured {ok}, threshold 9 (recomputed from "
        "episodes.csv)"])


def test_robustness_target_4_from_noise_and_patterns(tmp_path):
    from hexgait.config import load_config
    from hexgait.gait import analysis
    from hexgait.gait.memory import GaitMemory

    done = _invoke("robustness", WALSH63, "--targets", "4", "--quick", "--out", str(tmp_path),
                   "--quiet")
    assert done.exit_code == 0, done.output
    folder = _run_folder(tmp_path, "robustness")
    assert _rows(folder / "episodes.csv") == []  # target 4 runs no episode
    noise = {int(r["flips"]): r for r in _rows(folder / "noise.csv")}
    patterns = _rows(folder / "patterns.csv")
    claims = list(_claims(folder).values())
    one, two = (int(noise[k]["next_exact"]) / int(noise[k]["cues"]) for k in (1, 2))
    fixed = sum(r["fixed_point"] == "1" for r in patterns)
    completed = sum(r["completed"] == "1" for r in patterns)
    assert [c["value"] for c in claims] == [one, two, fixed, completed]
    # the same numbers straight from the memory, with the quick noise table's 300 samples
    memory = GaitMemory.from_config(load_config(WALSH63))
    table = analysis.noise_table(memory, 2, samples=300)
    assert (one, two) == (table[1].next_exact, table[2].next_exact)
    assert fixed == sum(analysis.fixed_points(memory)) and len(patterns) == 8
    assert [c["pass"] for c in claims] == [one >= 0.95, two >= 0.8, fixed == 8, completed == 8]
    checked = _invoke("check", str(folder))
    assert checked.exit_code == 0, checked.output
    assert len(_missed_lines(checked.output)) == sum(not c["pass"] for c in claims)


def test_noise_table_command_claims_and_check(tmp_path):
    done = _invoke("noise-table", "--max-flips", "2", "--samples", "50", "--seed", "1",
                   "--out", str(tmp_path))
    assert done.exit_code == 0, done.output
    folder = _run_folder(tmp_path, "noise-table")
    rows = _rows(folder / "noise.csv")
    assert [(r["rule"], r["flips"]) for r in rows] == [
        (rule, str(k)) for rule in ("orthogonal", "correlation") for k in range(3)]
    claims = _claims(folder)
    want = {(r["rule"], int(r["flips"])): int(r["next_exact"]) / int(r["cues"]) for r in rows
            if r["flips"] != "0"}
    got = {(c["rule"], c["flips"]): c["value"] for c in claims.values()}
    assert got == want
    for c in claims.values():
        assert c["pass"] is (c["value"] >= {1: 0.95, 2: 0.80}[c["flips"]])
    markdown = (folder / "noise_table.md").read_text()
    assert "Made by `hexgait noise-table --max-flips 2 --samples 50 --seed 1`" in markdown
    o1 = next(r for r in rows if r["rule"] == "orthogonal" and r["flips"] == "1")
    assert f"| 1 | {o1['cues']} | {int(o1['next_exact']) / int(o1['cues']):.3f} |" in markdown
    checked = _invoke("check", str(folder))
    failing = [c for c in claims.values() if not c["pass"]]
    assert checked.exit_code == 0, checked.output
    assert len(_missed_lines(checked.output)) == len(failing)

    def one_more_exact(rows):
        row = next(r for r in rows if r["rule"] == "orthogonal" and r["flips"] == "1")
        row["next_exact"] = str(int(row["next_exact"]) - 1)

    _edit(folder, "noise.csv", one_more_exact, reseal=True)
    bad = _invoke("check", str(folder))
    assert bad.exit_code == 1 and "noise.csv gives" in bad.output, bad.output


def test_noise_table_reproduces_the_docs_table(tmp_path):
    """docs/noise_table.md's rows are the command's, at the command line the doc names."""
    doc = (ROOT / "docs" / "noise_table.md").read_text()
    (command,) = [line.split("`")[1] for line in doc.splitlines() if line.startswith("Made by")]
    args = command.split()[1:]
    assert args[0] == "noise-table"
    done = _invoke(*args, "--out", str(tmp_path))
    assert done.exit_code == 0, done.output
    made = (_run_folder(tmp_path, "noise-table") / "noise_table.md").read_text()
    table = [line for line in made.splitlines() if line.startswith("| ")]
    assert len(table) > 3 and table == [line for line in doc.splitlines()
                                        if line.startswith("| ")]


@pytest.mark.parametrize(("args", "needle"), [
    (["robustness", "--targets", "5"], "--targets '5': expected target numbers from 1, 2, 3, 4"),
    (["robustness", "--targets", ""], "--targets '': expected"),
    (["robustness", "--targets", "1,x"], "--targets '1,x': expected"),
    (["robustness", "--seeds", "0"], "--seeds '0': expected a whole number from 1 to 10000"),
    (["robustness", "--seeds", "two"], "--seeds 'two': expected a whole number"),
    (["robustness", "--set", "memory.recal=1"],
     "--set memory.recal=1: memory.recal: no such config key"),
    (["robustness", "--set", "memory.recall=fast"],
     "--set memory.recall=fast: memory.recall: Input should be"),
    (["robustness", "--set", "novalue"], "--set novalue: 'novalue': expected KEY=VALUE"),
    (["noise-table", "--max-flips", "-1"], "--max-flips '-1': expected a whole number from 0"),
    (["noise-table", "--samples", "0"], "--samples '0': expected a whole number from 1"),
    (["noise-table", "--seed", "x"], "--seed 'x': expected a whole number"),
])
def test_bad_options_are_one_line_and_exit_2(tmp_path, args, needle):
    out = tmp_path / "results"
    result = _invoke(*args, "--out", str(out))
    assert result.exit_code == 2, result.output
    (line,) = result.output.strip().splitlines()
    assert line.startswith("error: ") and needle in line and "Traceback" not in line
    assert not out.exists()  # nothing run, no folder


def test_check_refuses_a_malformed_record_of_the_run(walking_run, tmp_path):
    """The seeds and targets the claims are recomputed for come from the manifest: a
    manifest that does not give them is exit 2, one line."""
    copy = tmp_path / "copy"
    shutil.copytree(walking_run, copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    manifest["targets"] = [7]
    manifest.pop(SEAL)
    manifest[SEAL] = manifest_digest(manifest)
    (copy / "manifest.json").write_text(json.dumps(manifest))
    result = _invoke("check", str(copy))
    assert result.exit_code == 2, result.output
    (line,) = result.output.strip().splitlines()
    assert "'targets' is not a list of 1, 2, 3, 4" in line


def test_an_interrupted_run_is_incomplete_and_exit_130(tmp_path, monkeypatch):
    from hexgait.study.experiments import robustness as rb

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(rb, "measure", interrupted)
    result = _invoke("robustness", "--targets", "4", "--out", str(tmp_path), "--quiet")
    assert result.exit_code == 130 and "INCOMPLETE" in result.output
    manifest = json.loads((_run_folder(tmp_path, "robustness") / "manifest.json").read_text())
    assert manifest["status"] == "INCOMPLETE" and "claims" not in manifest
