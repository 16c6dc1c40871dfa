"""motion.npz: the whole simulated state of a run at the path sampling rate
(`simulation.path_every_s`), compact, for replay and video.

Arrays: `t` (n,) s on the run's clock (0: the first recall; negative while settling), `qpos`
(n, nq) MuJoCo's full generalized positions of the config's world, `contact` (n, 6) each
foot's touch switch (`legs`: names.LEGS), `target` (n, 12) the servo targets in rad
(`joints`: names.JOINTS). Written whole (atomic); read without pickles."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hexgait.config import ExperimentConfig
from hexgait.gait.patterns import PatternCodec, build_patterns
from hexgait.names import JOINTS, LEGS
from hexgait.runs import atomic_write

MOTION_FILE = "motion.npz"
MOTION_KEYS = ("t", "qpos", "contact", "target")


def write_motion(path: str | Path, motion: dict[str, np.ndarray]) -> Path:
    path = Path(path)
    with atomic_write(path, "wb") as handle:
        np.savez_compressed(handle, **{k: motion[k] for k in MOTION_KEYS},
                            legs=np.array(LEGS), joints=np.array(JOINTS))
    return path


#: The largest motion.npz read, packed or unpacked (a long simulate run is a few MB).
MAX_MOTION_BYTES = 512 << 20


def read_motion(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a motion.npz; ValueError (one line) when it is not one."""
    import zipfile

    path = Path(path)
    try:
        size = path.stat().st_size
        with zipfile.ZipFile(path) as archive:
            unpacked = sum(info.file_size for info in archive.infolist())
    except (OSError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: not a readable motion.npz ({exc})") from None
    if size > MAX_MOTION_BYTES or unpacked > MAX_MOTION_BYTES:
        raise ValueError(f"{path}: {max(size, unpacked):,} bytes (unpacked); at most "
                         f"{MAX_MOTION_BYTES:,} are read")
    try:
        with np.load(path, allow_pickle=False) as data:
            out = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError) as exc:
        raise ValueError(f"{path}: not a readable motion.npz ({exc})") from None
    missing = [k for k in MOTION_KEYS if k not in out]
    if missing:
        raise ValueError(f"{path}: lacks {', '.join(missing)}")
    n = len(out["t"])
    if any(len(out[k]) != n for k in MOTION_KEYS) or out["qpos"].ndim != 2:
        raise ValueError(f"{path}: its arrays do not have one row per sample")
    return out


def commanded_gaits(config: ExperimentConfig, motion: dict[str, np.ndarray],
                    tolerance_deg: float = 1.0) -> tuple[list[float], list[str]]:
    """The virtual robot knows no recalls, only the poses it is sent: (times, gaits) where the
    servo targets reached a stored pattern's next pose (within `tolerance_deg` on every
    joint), with that pattern's gait. A pose two gaits share keeps the gait before it. The
    PC's run-robot folder has the recalls themselves."""
    codec = PatternCodec.from_layout(config.layout)
    patterns = build_patterns(config.gaits, codec)
    poses = np.array([codec.pose_angles(p) for p in patterns.next_poses])  # (P, 12)
    distance = np.abs(motion["target"][:, None, :] - poses[None]).max(axis=2)  # (n, P)
    hits = distance < np.radians(tolerance_deg)
    times: list[float] = []
    gaits: list[str] = []
    for i in np.flatnonzero(hits.any(axis=1)):
        found = {patterns.gait_of[k] for k in np.flatnonzero(hits[i])}
        now = gaits[-1] if gaits and gaits[-1] in found else min(found)
        if not gaits or now != gaits[-1]:
            times.append(float(motion["t"][i]))
            gaits.append(now)
    return times, gaits
