"""`hexgait view` (docs/viewer.md): the page in a real headless browser (Debian's chromium
driven by selenium) loads, shows the model and plays; bad input is one line.

The browser test skips only when chromium, its driver or selenium is missing AND
HEXGAIT_REQUIRE_BROWSER is unset; .ci/run sets it, so CI cannot skip it silently."""

from __future__ import annotations

import csv
import io
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hexgait.config import load_config
from hexgait.study.experiments.simulate import simulate

REPO = Path(__file__).resolve().parents[1]
HEXGAIT = [sys.executable, "-m", "hexgait.cli"]
STEPS = 12  # recalls: 3.6 s of motion after 0.5 s of settling


def _browser() -> tuple[str, str] | str:
    """(chromium, chromedriver) paths, or why there are none."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    missing = [name for name, path in (("chromium", chromium), ("chromium-driver", driver))
               if path is None]
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing.append("selenium (pip install 'hexgait[test]')")
    if missing:
        return "missing: " + ", ".join(missing)
    return chromium, driver


@pytest.fixture(scope="module")
def browser():
    found = _browser()
    if isinstance(found, str):
        if os.environ.get("HEXGAIT_REQUIRE_BROWSER") == "1":
            pytest.fail(f"HEXGAIT_REQUIRE_BROWSER=1 but the headless browser is {found}")
        pytest.skip(f"no headless browser ({found}); apt-get install chromium "
                    "chromium-driver, as .ci/run does")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = found[0]
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--window-size=900,900"):
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service(found[1]), options=options)
    yield driver
    driver.quit()


@pytest.fixture(scope="module")
def sim_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("view")
    cfg_file = tmp / "short.yaml"
    cfg_file.write_text(f"simulation: {{recall_steps: {STEPS}}}\n")
    return simulate(load_config(cfg_file), tmp / "results", echo=lambda *_: None)


def _start(*args) -> tuple[subprocess.Popen, str]:
    """`hexgait view ARGS` in a child process (MuJoCo picks its GL backend at import, once a
    process) and the URL it prints."""
    proc = subprocess.Popen([*HEXGAIT, "view", *map(str, args)], cwd=REPO, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    line = proc.stdout.readline()  # blocks until the server listens, or the command ends
    found = re.search(r"http://\S+", line)
    if found is None:
        proc.kill()
        pytest.fail(f"view printed no URL: {line!r} {proc.stderr.read()}")
    return proc, found.group(0)


@pytest.fixture(scope="module")
def viewer(sim_run):
    proc, url = _start(sim_run, "--port", 0)
    yield url
    proc.terminate()
    proc.wait(timeout=30)


def _seconds(text: str) -> float:
    return float(re.fullmatch(r"t = (-?[0-9.]+) s", text).group(1))


def test_the_page_shows_the_model_and_its_playhead_moves(browser, viewer, sim_run):
    from PIL import Image
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    assert viewer.startswith("http://127.0.0.1:")  # this machine only, by default
    browser.get(viewer)
    wait = WebDriverWait(browser, 20)
    wait.until(lambda d: d.execute_script(
        "const f = document.getElementById('frame');"
        "return document.body.dataset.ready === '1' && f.complete && f.naturalWidth > 0"))
    assert browser.execute_script("return document.getElementById('frame').naturalWidth") == 640
    assert browser.find_element(By.ID, "title").text.startswith("simulate ")
    # the model appears: MuJoCo's picture of floor and robot, not a blank image
    shot = np.asarray(Image.open(io.BytesIO(
        browser.find_element(By.ID, "frame").screenshot_as_png)).convert("RGB"))
    colours = len(np.unique(shot.reshape(-1, 3), axis=0))
    assert shot.shape[0] > 400 and colours > 500 and shot.std() > 20, (colours, shot.std())
    start = _seconds(browser.find_element(By.ID, "time").text)
    assert start == pytest.approx(-0.5)  # the first sample, while settling
    assert len(browser.find_elements(By.CSS_SELECTOR, "#feet .foot")) == 6
    first_src = browser.find_element(By.ID, "frame").get_attribute("src")
    browser.find_element(By.ID, "play").click()  # at 1x
    wait.until(lambda d: _seconds(d.find_element(By.ID, "time").text) > 0.5)
    text, scrub, src = _read(browser)  # together: the page keeps playing
    now = _seconds(text)
    assert float(scrub) == pytest.approx(now, abs=0.02) and now > start + 1.0
    assert src != first_src  # a later sample's frame
    # the recall of the moment and some foot on the ground, from the run's own records
    assert re.fullmatch(r"recall \d+: \w+", browser.find_element(By.ID, "label").text)
    assert browser.find_element(By.ID, "gait").text != "-"
    assert browser.find_elements(By.CSS_SELECTOR, "#feet .foot.down")
    # pause holds the playhead
    browser.find_element(By.ID, "play").click()
    held = _seconds(_read(browser)[0])
    time.sleep(0.5)
    assert _seconds(_read(browser)[0]) == pytest.approx(held, abs=0.02)
    # the scrubber moves the playhead; at 2x it runs two seconds of the run a second
    browser.execute_script(
        "const s = document.getElementById('scrub'); s.value = -0.5;"
        "s.dispatchEvent(new Event('input'));"
        "document.getElementById('speed').value = '2';")
    wait.until(lambda d: _seconds(_read(d)[0]) == -0.5)
    browser.find_element(By.ID, "play").click()
    wait.until(lambda d: _seconds(_read(d)[0]) > -0.5)
    # two readings of the playhead a wall-clock second apart (the lag of each, a frame of the
    # page at most, is about the same)
    first, began = _seconds(_read(browser)[0]), time.monotonic()
    time.sleep(1.0)
    second, ended = _seconds(_read(browser)[0]), time.monotonic()
    rate = (second - first) / (ended - began)
    assert second < 3.6 and 1.5 < rate < 2.5, (first, second, rate)
    # the space bar pauses (the scrubber has the focus, as after a drag)
    from selenium.webdriver.common.keys import Keys

    browser.find_element(By.ID, "scrub").send_keys(Keys.SPACE)
    assert browser.find_element(By.ID, "play").text == "play"
    held = _seconds(_read(browser)[0])
    time.sleep(0.3)
    assert _seconds(_read(browser)[0]) == pytest.approx(held, abs=0.02)


def _read(browser) -> list[str]:
    return browser.execute_script(
        "const g = (id) => document.getElementById(id);"
        "return [g('time').textContent, g('scrub').value, g('frame').src]")


def test_the_motion_the_page_plays_is_the_runs(viewer, sim_run):
    import json
    import urllib.request

    import hexgait

    with urllib.request.urlopen(viewer + "motion.json", timeout=30) as response:
        meta = json.load(response)
    run = hexgait.load_run(sim_run)
    np.testing.assert_allclose(meta["t"], run.motion["t"], atol=1e-6)
    np.testing.assert_array_equal(meta["contact"], run.motion["contact"].astype(int))
    assert len(meta["labels"]) == STEPS and meta["labels"][0].startswith("recall 0: F1")
    with urllib.request.urlopen(viewer + "frame/3.jpg", timeout=30) as response:
        assert response.headers["Content-Type"] == "image/jpeg"
        assert response.read()[:2] == b"\xff\xd8"


def _one_line_error(*args) -> str:
    out = subprocess.run([*HEXGAIT, "view", *map(str, args)], cwd=REPO, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 2, out
    assert "Traceback" not in out.stderr
    (line,) = out.stderr.strip().splitlines()
    return line


def test_bad_input_is_one_line(tmp_path, sim_run, viewer):
    line = _one_line_error(tmp_path)
    assert line.startswith("error:") and str(tmp_path) in line
    line = _one_line_error(sim_run, "--episode", "0")
    assert "--episode" in line and "one episode" in line
    from hexgait.config import default_config
    from hexgait.runs import open_run

    with open_run(tmp_path, "recall", default_config()) as recall:
        pass
    line = _one_line_error(recall.path)
    assert "holds many episodes" in line and "--episode POSE" in line
    with open_run(tmp_path, "benchmark-report", default_config()) as other:
        pass
    line = _one_line_error(other.path)
    assert "is a benchmark-report run; view takes simulate or virtual-robot runs" in line
    port = viewer.rstrip("/").rsplit(":", 1)[1]
    line = _one_line_error(sim_run, "--port", port)
    assert line == (f"error: --port {port}: already in use on 127.0.0.1; choose another, or "
                    "--port 0 for any free one")


def test_a_benchmark_episode_is_simulated_again_as_the_benchmark_ran_it(tmp_path):
    """`view` / `render` --episode CONTROLLER/TERRAIN/FAULT/SEED: the point's config from the
    suite in the manifest, the episode run again alone walks what benchmark.csv says it
    walked in its batch (with a fault-free reference beside it there)."""
    from hexgait.study.experiments import benchmark as bench
    from hexgait.study.experiments.episodes import run_motion
    from hexgait.study.views.video import VideoError

    faults = {"sensors.touch_faults.reversed": 2, "sensors.touch_faults.model": "periodic",
              "sensors.touch_faults.interval_steps": 1}
    suite = bench.parse_suite({
        "name": "tiny", "seeds": 2, "chunk_size": 2, "duration_s": 1.2,
        "base": {"world.obstacles": [], "experiments.grid.goal_m": 0.02},
        "controllers": {"associatron": {}, "tripod": {"controller.kind": "tripod"}},
        "terrains": {"flat": {}}, "faults": {"none": {}, "touch2": faults}}, "tiny.yaml")
    run_dir = bench.run_benchmark(suite, tmp_path, echo=lambda _s: None)
    rows = {(r["controller"], r["fault"], r["seed"]): float(r["progress_m"])
            for r in csv.DictReader((run_dir / "benchmark.csv").open(newline=""))}
    for episode in ("associatron/flat/touch2/1", "tripod/flat/none/0"):
        rm = run_motion(run_dir, episode, verb="view")
        assert rm.note == "", rm.note  # its progress is benchmark.csv's, to 1e-5 m
        controller, _, fault, seed = episode.split("/")
        assert rows[(controller, fault, seed)] > 0.01  # it walked: the check means something
        assert rm.contact is not None and rm.contact.shape == (len(rm.t), 6)
        assert rm.labels and rm.title == f"benchmark {run_dir.name}, {episode}"
    with pytest.raises(VideoError, match=r"^--episode memory/flat/none/0: expected "
                                         r"CONTROLLER/TERRAIN/FAULT/SEED, e\.g\. "
                                         r"associatron/flat/none/0, with controllers "
                                         r"associatron, tripod;"):
        run_motion(run_dir, "memory/flat/none/0")
    with pytest.raises(VideoError, match="holds many episodes; choose one with --episode "
                                         "CONTROLLER/TERRAIN/FAULT/SEED"):
        run_motion(run_dir)


def test_view_run_from_python_serves_until_stopped(sim_run):
    """`hexgait.view_run` in a fresh process (MuJoCo takes its GL backend at import):
    a URL on 127.0.0.1 that serves the page, then nothing once stopped."""
    code = (
        "import sys, urllib.request, hexgait\n"
        "viewer = hexgait.view_run(sys.argv[1])\n"
        "page = urllib.request.urlopen(viewer.url, timeout=30).read()\n"
        "print(viewer.url, b'id=\"scrub\"' in page)\n"
        "viewer.stop()\n"
        "try:\n"
        "    urllib.request.urlopen(viewer.url, timeout=5)\n"
        "except OSError:\n"
        "    print('stopped')\n")
    out = subprocess.run([sys.executable, "-c", code, str(sim_run)], cwd=REPO,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    url, has_scrubber, stopped = out.stdout.split()
    assert re.fullmatch(r"http://127\.0\.0\.1:\d+/", url) and has_scrubber == "True"
    assert stopped == "stopped"


def test_a_virtual_robot_folder_shows_the_commanded_gaits_and_touch(tmp_path, sim_run):
    """A virtual-robot folder (here: a simulate run's motion.npz under that command) plays
    with the gaits of the poses the robot was sent and its feet's switches."""
    from hexgait.runs import open_run
    from hexgait.study.experiments.episodes import run_motion
    from hexgait.study.rundata.data import read_run_config
    from hexgait.study.views.web_view import motion_json

    _, config = read_run_config(sim_run)
    with open_run(tmp_path, "virtual-robot", config) as run:
        shutil.copy(sim_run / "motion.npz", run.path / "motion.npz")
    meta = motion_json(run_motion(run.path, verb="view"))
    assert meta["labels"] and all(label.startswith("commanded: ") for label in meta["labels"])
    assert meta["gaits"][0] == "forward" and meta["family"][0] == "forward"
    motion = np.load(sim_run / "motion.npz")
    assert meta["contact"] == motion["contact"].astype(int).tolist()
    assert meta["legs"] == ["L1", "L2", "L3", "R1", "R2", "R3"]
