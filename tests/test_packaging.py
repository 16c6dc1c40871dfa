"""An installed hexgait (a wheel, not the checkout) finds its model and default config."""

import subprocess
import sys
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_wheel_carries_the_model_and_finds_it(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
                    "--no-build-isolation", "-w", str(tmp_path / "dist"), str(REPO)],
                   check=True, capture_output=True)
    (wheel,) = (tmp_path / "dist").glob("hexgait-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "hexgait/models/hexapod.xml" in names and "hexgait/models/scene.xml" in names
    assert "hexgait/data/default.yaml" in names
    assert "hexgait/study/views/web_view.html" in names  # `hexgait view`'s page
    assert "hexgait/examples/basic_motion.yaml" in names  # `hexgait config --example`
    assert "hexgait/examples/robust/walsh63.yaml" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    target = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(target)
    assert "hexgait/calibration/servos.yaml" in names
    code = ("import hexgait.sim.model as s, hexgait.config as c; "
            "import hexgait.hardware.calibration as h; "
            "print(s.model_dir()); print(c.default_config().seed); "
            "print(h.default_calibration_dir())")
    # run from an empty folder with the unpacked wheel first on the path, not the checkout
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"},
                         check=True)
    folder, seed, calibration = out.stdout.split()
    assert Path(folder) == target / "hexgait" / "models"
    assert seed == "0"
    assert Path(calibration) == target / "hexgait" / "calibration"
    code = ("import hexgait.config as c; print(c.examples_dir()); "
            "print(c.example_config_text('basic_motion') == open("
            f"{str(REPO / 'configs' / 'basic_motion.yaml')!r}).read())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"},
                         check=True)
    assert out.stdout.split() == [str(target / "hexgait" / "examples"), "True"]


def test_sdist_carries_the_license_and_examples(tmp_path):
    import tarfile

    subprocess.run([sys.executable, "-m", "hatchling", "build", "-t", "sdist", "-d",
                    str(tmp_path)], check=True, capture_output=True, cwd=REPO)
    (sdist,) = tmp_path.glob("hexgait-*.tar.gz")
    names = {n.split("/", 1)[1] for n in tarfile.open(sdist).getnames() if "/" in n}
    assert {"LICENSE", "configs/basic_motion.yaml", "examples/notebook_tour.py"} <= names
