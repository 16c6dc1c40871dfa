"""Terrain as data: the ground of `world.terrain` (docs/terrain.md) as a height grid, boxes
and a floor plane, generated with numpy alone from the config and the robot's size.
`hexgait.sim.model` turns a `Ground` into MuJoCo geoms (an hfield, boxes, the floor plane).

Feature sizes left null in the config follow `difficulty` (0..1), linearly between the two
ends of `SCALES`, in units of the robot's leg length (`RobotScale`, measured on the model):
difficulty 0 is flat ground, 1 about what the robot's 27 mm foot lift can no longer clear."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hexgait.config import PATCH_KEYS, PatchConfig, StartConfig, TerrainConfig
from hexgait.reading import ConfigError

#: The last word of the terrain generator's seed ([seed, TERRAIN_STREAM]); the episodes'
#: streams (`hexgait.gait.sensors.Stream`) use other seeds, so no draw is shared.
TERRAIN_STREAM = 101
#: Bounds on what a terrain may build: hfield samples and boxes.
MAX_SAMPLES = 4_000_000
MAX_BOXES = 5_000
MAX_FILE_SIDE = 4096
MAX_FILE_BYTES = 256 << 20  # a 4096 x 4096 array of float64 is 128 MiB
#: Where steps and gaps begin ahead of the start when start_m is null: past the front feet
#: (0.14 m ahead of the torso centre) with room for the settle.
DEFAULT_START_M = 0.3
DEFAULT_STEP_COUNT = 5
#: Thickness of the hfield's base below its lowest point.
HFIELD_BASE_M = 0.05
#: A mixed course: level ground at z = 0 this far behind its first patch (the robot's rear
#: feet and the settle stand on it) and at the last patch's level this far past its end.
RUN_UP_M = 1.0
RUN_OUT_M = 1.0
#: A mixed course's floor plane lies this many leg lengths below its lowest surface: the
#: pits of gapped patches and the ground beside the course.
MIXED_FLOOR_L = 1.0
#: A heightfield patch's relief fades to the patch's level over this share of the patch's
#: length at each end, so it meets the patches before and after it without a step.
FADE_SHARE = 0.2

#: Feature sizes at difficulty 0 and 1, in leg lengths (slope_deg in degrees). Linear between.
SCALES: dict[str, dict[str, tuple[float, float]]] = {
    "heightfield": {"amplitude_m": (0.0, 0.25), "feature_m": (4.0, 2.0), "bump_m": (0.0, 0.1)},
    "steps": {"rise_m": (0.0, 0.3), "run_m": (3.0, 1.5)},
    "slope": {"slope_deg": (0.0, 20.0)},
    "blocks": {"block_height_m": (0.0, 0.3), "block_m": (2.0, 1.0)},
    "gapped": {"gap_m": (0.0, 0.4), "tile_m": (3.0, 1.5), "gap_depth_m": (1.0, 1.0)},
    "file": {"elevation_m": (0.0, 0.5)},
}
UNSCALED = {"slope_deg"}


@dataclass(frozen=True)
class RobotScale:
    """The robot's sizes that terrain features are scaled to (measured on the model)."""

    leg_m: float  # hip (lift axis) to the bottom of the foot, at home
    foot_radius_m: float


@dataclass(frozen=True)
class Box:
    center: tuple[float, float, float]
    half: tuple[float, float, float]
    yaw: float  # rad


@dataclass(frozen=True)
class HeightGrid:
    """Absolute heights (m) on a regular grid: rows from -y to +y, columns from -x to +x
    (MuJoCo's hfield order), spanning center +- half."""

    heights: np.ndarray  # (nrow, ncol)
    center: tuple[float, float]
    half: tuple[float, float]
    yaw: float = 0.0  # rad: the grid's x axis turned by yaw (a mixed course's patches)

    def at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear heights at points; -inf outside the grid. Exact at the samples (MuJoCo
        splits each cell into two triangles, so between samples the two differ slightly)."""
        nrow, ncol = self.heights.shape
        if self.yaw:  # into the grid's own axes, about its centre
            c, sn = math.cos(self.yaw), math.sin(self.yaw)
            dx, dy = x - self.center[0], y - self.center[1]
            x, y = self.center[0] + dx * c + dy * sn, self.center[1] - dx * sn + dy * c
        fx = (x - self.center[0] + self.half[0]) / (2 * self.half[0]) * (ncol - 1)
        fy = (y - self.center[1] + self.half[1]) / (2 * self.half[1]) * (nrow - 1)
        inside = (fx >= -1e-9) & (fx <= ncol - 1 + 1e-9) & (fy >= -1e-9) & (fy <= nrow - 1 + 1e-9)
        fx = np.clip(fx, 0, ncol - 1)
        fy = np.clip(fy, 0, nrow - 1)
        c0 = np.minimum(np.floor(fx).astype(int), ncol - 2)
        r0 = np.minimum(np.floor(fy).astype(int), nrow - 2)
        tx, ty = fx - c0, fy - r0
        h = self.heights
        z = ((1 - tx) * (1 - ty) * h[r0, c0] + tx * (1 - ty) * h[r0, c0 + 1]
             + (1 - tx) * ty * h[r0 + 1, c0] + tx * ty * h[r0 + 1, c0 + 1])
        return np.where(inside, z, -np.inf)


@dataclass(frozen=True)
class Ground:
    """Everything the robot can stand on: the floor plane (at floor_z, or tilted through
    `tilt_origin` rising by `tilt_rad` along `tilt_heading`), an optional height grid and boxes."""

    kind: str
    params: dict[str, float | int | str]  # the resolved feature sizes
    floor_z: float = 0.0
    tilt_rad: float = 0.0
    tilt_heading: float = 0.0
    tilt_origin: tuple[float, float] = (0.0, 0.0)
    grid: HeightGrid | None = None
    boxes: tuple[Box, ...] = ()
    fields: tuple[HeightGrid, ...] = ()  # a mixed course's heightfield patches, each its own


    def height_at(self, x, y) -> np.ndarray:
        """The top surface's height (m) at points (arrays of x and y)."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        s = ((x - self.tilt_origin[0]) * math.cos(self.tilt_heading)
             + (y - self.tilt_origin[1]) * math.sin(self.tilt_heading))
        z = self.floor_z + math.tan(self.tilt_rad) * s
        for grid in (self.grid, *self.fields):
            if grid is not None:
                z = np.maximum(z, grid.at(x, y))
        for box in self.boxes:
            c, sn = math.cos(box.yaw), math.sin(box.yaw)
            dx, dy = x - box.center[0], y - box.center[1]
            inside = ((np.abs(dx * c + dy * sn) <= box.half[0])
                      & (np.abs(-dx * sn + dy * c) <= box.half[1]))
            z = np.where(inside, np.maximum(z, box.center[2] + box.half[2]), z)
        return z


def terrain_seed(terrain: TerrainConfig, seed: int) -> int:
    """The terrain's own seed, else the config's `seed`."""
    return seed if terrain.seed is None else terrain.seed


def resolved(terrain: TerrainConfig, scale: RobotScale) -> dict[str, float | int | str]:
    """The kind's feature sizes: given values, else the difficulty's (`SCALES`)."""
    out: dict[str, float | int | str] = {}
    d = terrain.difficulty
    for key, (lo, hi) in SCALES.get(terrain.kind, {}).items():
        given = getattr(terrain, key)
        unit = 1.0 if key in UNSCALED else scale.leg_m
        out[key] = float(given) if given is not None else (lo + (hi - lo) * d) * unit
    if terrain.kind == "heightfield":
        out["resolution_m"] = (terrain.resolution_m if terrain.resolution_m is not None
                               else scale.foot_radius_m / 2)
    if terrain.kind in ("steps", "gapped"):
        out["start_m"] = DEFAULT_START_M if terrain.start_m is None else terrain.start_m
    if terrain.kind == "mixed":
        out["start_m"] = 0.0 if terrain.start_m is None else terrain.start_m
        out["patches"] = len(terrain.patches or ())
    if terrain.kind == "steps":
        out["count"] = DEFAULT_STEP_COUNT if terrain.count is None else terrain.count
        out["direction"] = terrain.direction or "up"
    return out


def difficulty_table(kind: str, scale: RobotScale, levels=(0.0, 0.25, 0.5, 0.75, 1.0)
                     ) -> dict[str, list[float]]:
    """{key: value at each level} of a kind's difficulty-driven sizes (docs/terrain.md)."""
    rows: dict[str, list[float]] = {}
    for d in levels:
        t = TerrainConfig(kind=kind, difficulty=d,
                          path="x.npy" if kind == "file" else None)  # type: ignore[arg-type]
        for key, value in resolved(t, scale).items():
            if key in SCALES.get(kind, {}):
                rows.setdefault(key, []).append(float(value))
    return rows


def generate(terrain: TerrainConfig, start: StartConfig, seed: int, scale: RobotScale
             ) -> Ground:
    """The ground of `world.terrain`, laid out from the config's `start` (heading, position)
    and drawn from its `seed`. Same parts, same arrays, bit for bit."""
    t = terrain
    p = resolved(t, scale)
    rng = np.random.default_rng([terrain_seed(t, seed), TERRAIN_STREAM])
    heading = math.radians(start.heading_deg if t.heading_deg is None else t.heading_deg)
    if t.kind == "flat":
        return Ground("flat", p)
    if t.kind in ("heightfield", "file"):
        grid = _relief(t, p, rng) if t.kind == "heightfield" else \
            _from_file(t, float(p["elevation_m"]))
        # the floor plane lies under the field's base: outside the field, never through it
        return Ground(t.kind, p, floor_z=float(grid.heights.min()) - HFIELD_BASE_M, grid=grid)
    if t.kind == "slope":
        return Ground(t.kind, p, tilt_rad=math.radians(float(p["slope_deg"])),
                      tilt_heading=heading, tilt_origin=tuple(start.position))
    frame = _Frame(t.center, t.size_m, heading, start.position)
    if t.kind == "steps":
        return Ground(t.kind, p, boxes=_steps(frame, p))
    if t.kind == "blocks":
        return Ground(t.kind, p, boxes=_blocks(frame, p, rng))
    if t.kind == "gapped":
        return Ground(t.kind, p, floor_z=-float(p["gap_depth_m"]), boxes=_gapped(frame, p))
    if t.kind == "mixed":
        return _mixed(t, start, heading, terrain_seed(t, seed), scale)
    raise AssertionError(t.kind)  # pragma: no cover - the config's Literal lists the kinds


# -- generators ----------------------------------------------------------------------------------

def _relief(t: TerrainConfig, p: dict, rng: np.random.Generator) -> HeightGrid:
    """Smooth random relief (white noise low-passed by a Gaussian of sigma feature_m / 4,
    scaled so its largest deviation is amplitude_m) plus uniform bumps in [0, bump_m) at
    every sample."""
    res = float(p["resolution_m"])
    ncol = round(t.size_m[0] / res) + 1
    nrow = round(t.size_m[1] / res) + 1
    if nrow * ncol > MAX_SAMPLES:
        raise ConfigError([f"world.terrain.resolution_m: {res:g} m over {t.size_m[0]:g} x "
                           f"{t.size_m[1]:g} m would need {nrow * ncol:,} samples; at most "
                           f"{MAX_SAMPLES:,} are allowed (coarser resolution or smaller size_m)"])
    noise = rng.standard_normal((nrow, ncol))
    bumps = rng.uniform(0.0, 1.0, (nrow, ncol)) * float(p["bump_m"])
    sigma = float(p["feature_m"]) / 4
    ky = np.fft.fftfreq(nrow, d=t.size_m[1] / (nrow - 1))
    kx = np.fft.rfftfreq(ncol, d=t.size_m[0] / (ncol - 1))
    gain = np.exp(-2 * math.pi ** 2 * sigma ** 2 * (ky[:, None] ** 2 + kx[None, :] ** 2))
    relief = np.fft.irfft2(np.fft.rfft2(noise) * gain, s=noise.shape)
    relief -= relief.mean()
    peak = np.abs(relief).max()
    relief = relief / peak * float(p["amplitude_m"]) if peak > 0 else relief * 0.0
    return HeightGrid(relief + bumps, tuple(t.center), (t.size_m[0] / 2, t.size_m[1] / 2))


def _from_file(t: TerrainConfig, elevation: float) -> HeightGrid:
    """A .npy array (row 0 at -y, MuJoCo's order) or a grayscale .png (seen as a map from
    above: its top row at +y), scaled to [0, elevation_m]. The file's size, and the array's or
    image's shape and type from its header, are checked before anything is decoded."""
    assert t.path is not None
    path = Path(t.path)
    key = "world.terrain.path"
    try:
        size = path.stat().st_size
        if not path.is_file():
            raise ConfigError([f"{key}: {str(path)!r} is not a regular file"])
        if size > MAX_FILE_BYTES:
            raise ConfigError([f"{key}: {str(path)!r} is {size:,} bytes; at most "
                               f"{MAX_FILE_BYTES:,} are allowed"])
        if path.suffix.lower() == ".npy":
            data = _read_npy(path, key)
        else:
            data = np.flipud(_read_png(path, key))
    except ConfigError:
        raise
    except (OSError, ValueError, EOFError, SyntaxError) as exc:
        raise ConfigError([f"{key}: cannot read {str(path)!r}: {str(exc)[:160]}"]) from None
    if data.ndim != 2 or min(data.shape) < 2 or max(data.shape) > MAX_FILE_SIDE \
            or data.dtype.kind not in "iuf":
        raise ConfigError([f"{key}: {str(path)!r} must hold a 2-d array of numbers, each side "
                           f"2..{MAX_FILE_SIDE}; got shape {data.shape} of {data.dtype}"])
    data = data.astype(float)
    if not np.isfinite(data).all():
        raise ConfigError([f"{key}: {str(path)!r} holds NaN or infinite heights"])
    span = data.max() - data.min()
    heights = (data - data.min()) / span * elevation if span > 0 else data * 0.0
    return HeightGrid(heights, tuple(t.center), (t.size_m[0] / 2, t.size_m[1] / 2))


def _shape_problem(path: Path, key: str, shape: tuple[int, ...], kind: str) -> None:
    if len(shape) != 2 or min(shape) < 2 or max(shape) > MAX_FILE_SIDE or kind not in "iuf":
        raise ConfigError([f"{key}: {str(path)!r} must hold a 2-d array of numbers, each side "
                           f"2..{MAX_FILE_SIDE}; its header says shape {shape} of kind "
                           f"{kind!r}"])


def _read_npy(path: Path, key: str) -> np.ndarray:
    """The array, after its header's shape and dtype are checked (a header may claim any
    size; nothing is allocated before the check)."""
    from numpy.lib import format as npy

    with path.open("rb") as handle:
        version = npy.read_magic(handle)
        read_header = {(1, 0): npy.read_array_header_1_0,
                       (2, 0): npy.read_array_header_2_0}.get(version)
        if read_header is None:
            raise ConfigError([f"{key}: {str(path)!r}: .npy format version {version} is not "
                               "supported"])
        shape, _fortran, dtype = read_header(handle)
        _shape_problem(path, key, tuple(shape), dtype.kind)
    return np.load(path, allow_pickle=False)


def _read_png(path: Path, key: str) -> np.ndarray:
    """The image's pixels, after its header's size is checked (Pillow reads the header
    first, decoding only on demand)."""
    import warnings

    from PIL import Image

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Image.DecompressionBombWarning)  # sized below
        try:
            img = Image.open(path)
        except Image.DecompressionBombError:
            raise ConfigError([f"{key}: {str(path)!r}: its header claims an image of over "
                               f"{2 * Image.MAX_IMAGE_PIXELS:,} pixels; each side must be "
                               f"2..{MAX_FILE_SIDE}"]) from None
    with img:
        width, height = img.size
        _shape_problem(path, key, (height, width), "u")
        image = np.asarray(img)
    if image.ndim == 3:
        if image.shape[2] == 4:
            image = image[..., :3]
        if not (image == image[..., :1]).all():
            raise ConfigError([f"world.terrain.path: {str(path)!r} is a colour image; a height "
                               "map must be grayscale"])
        image = image[..., 0]
    return image


@dataclass(frozen=True)
class _Frame:
    """The terrain rectangle turned to the heading: s along it, w across, from its centre;
    s0 is the start position's s."""

    center: tuple[float, float]
    size: tuple[float, float]
    heading: float
    start: tuple[float, float]

    @property
    def s0(self) -> float:
        return ((self.start[0] - self.center[0]) * math.cos(self.heading)
                + (self.start[1] - self.center[1]) * math.sin(self.heading))

    def box(self, s_lo: float, s_hi: float, w_lo: float, w_hi: float, z_lo: float,
            z_hi: float) -> Box:
        c, sn = math.cos(self.heading), math.sin(self.heading)
        s, w = (s_lo + s_hi) / 2, (w_lo + w_hi) / 2
        return Box((self.center[0] + s * c - w * sn, self.center[1] + s * sn + w * c,
                    (z_lo + z_hi) / 2),
                   ((s_hi - s_lo) / 2, (w_hi - w_lo) / 2, (z_hi - z_lo) / 2), self.heading)

    def strip(self, s_lo: float, s_hi: float, z_lo: float, z_hi: float) -> Box | None:
        """A box across the whole width over [s_lo, s_hi] clipped to the rectangle."""
        lo, hi = max(s_lo, -self.size[0] / 2), min(s_hi, self.size[0] / 2)
        if hi <= lo or z_hi <= z_lo:
            return None
        return self.box(lo, hi, -self.size[1] / 2, self.size[1] / 2, z_lo, z_hi)


def _check_boxes(n: int, key: str) -> None:
    if n > MAX_BOXES:
        raise ConfigError([f"world.terrain.{key}: would build {n:,} boxes; at most "
                           f"{MAX_BOXES:,} are allowed (larger features or smaller size_m)"])


def _steps(f: _Frame, p: dict) -> tuple[Box, ...]:
    """count risers of rise_m, run_m apart, the first start_m ahead of the start along the
    heading; up: the floor, then each step higher; down: a landing count * rise_m high at the
    start, each step lower, then the floor."""
    rise, run, n = float(p["rise_m"]), float(p["run_m"]), int(p["count"])
    first = f.s0 + float(p["start_m"])
    edges = [-math.inf] + [first + k * run for k in range(n)] + [math.inf]
    levels = list(range(n + 1)) if p["direction"] == "up" else list(range(n, -1, -1))
    boxes = [f.strip(edges[k], edges[k + 1], 0.0, levels[k] * rise) for k in range(n + 1)]
    return tuple(b for b in boxes if b is not None)


def _blocks(f: _Frame, p: dict, rng: np.random.Generator) -> tuple[Box, ...]:
    """A grid of blocks, heights uniform in [0, block_height_m); the block side is rounded so
    that whole blocks tile size_m."""
    nx = max(1, round(f.size[0] / float(p["block_m"])))
    ny = max(1, round(f.size[1] / float(p["block_m"])))
    _check_boxes(nx * ny, "block_m")
    heights = rng.uniform(0.0, 1.0, (nx, ny)) * float(p["block_height_m"])
    bx, by = f.size[0] / nx, f.size[1] / ny
    boxes = [f.box(-f.size[0] / 2 + i * bx, -f.size[0] / 2 + (i + 1) * bx,
                   -f.size[1] / 2 + j * by, -f.size[1] / 2 + (j + 1) * by, 0.0, heights[i, j])
             for i in range(nx) for j in range(ny) if heights[i, j] > 0]
    return tuple(boxes)


def _gapped(f: _Frame, p: dict) -> tuple[Box, ...]:
    """Solid floor (top at 0, gap_depth_m thick, over a floor plane at -gap_depth_m) up to
    start_m ahead of the start, then gaps of gap_m between tiles of tile_m across the heading."""
    gap, tile, depth = float(p["gap_m"]), float(p["tile_m"]), float(p["gap_depth_m"])
    end = f.size[0] / 2
    edges = [(-math.inf, f.s0 + float(p["start_m"]))]
    s = edges[0][1]
    if gap > 0:
        _check_boxes(int((end - s) / (gap + tile)) + 2, "tile_m")
        while s + gap < end:
            edges.append((s + gap, s + gap + tile))
            s += gap + tile
    else:
        edges = [(-math.inf, math.inf)]
    boxes = [f.strip(lo, hi, -depth, 0.0) for lo, hi in edges]
    return tuple(b for b in boxes if b is not None)


# -- mixed courses -------------------------------------------------------------------------------

def patch_terrain(course: TerrainConfig, patch: PatchConfig) -> TerrainConfig:
    """The patch as a terrain of its kind (its keys, its difficulty, else the course's), so
    that its feature sizes resolve as that kind's do (`resolved`, `SCALES`)."""
    keys = {k: getattr(patch, k) for k in PATCH_KEYS.get(patch.kind, ())
            if getattr(patch, k) is not None}
    difficulty = course.difficulty if patch.difficulty is None else patch.difficulty
    return TerrainConfig(kind=patch.kind, difficulty=difficulty, **keys)


def _mixed(t: TerrainConfig, start: StartConfig, heading: float, seed: int,
           scale: RobotScale) -> Ground:
    """The patches in order along the heading from start_m ahead of the start, each at the
    level the one before left (steps move it), `size_m[1]` wide; level ground before and after
    (RUN_UP_M, RUN_OUT_M), a floor plane below it all. Patch n draws from its own stream
    [seed, TERRAIN_STREAM, n]: changing one patch leaves the others' draws alone."""
    patches = t.patches or ()
    width = t.size_m[1]
    first = float(t.start_m or 0.0)
    # a frame whose centre is the start position and whose width is the course's: s is
    # measured from the start, the rectangle's length is unbounded (strips are not clipped)
    frame = _Frame(tuple(start.position), (math.inf, width), heading, tuple(start.position))
    level = 0.0
    plans = []  # (kind, s_lo, s_hi, level in, resolved sizes, rng)
    s = first
    for n, patch in enumerate(patches):
        p = resolved(patch_terrain(t, patch), scale)
        rng = np.random.default_rng([seed, TERRAIN_STREAM, n])
        plans.append((n, patch, s, s + patch.length_m, level, p, rng))
        if patch.kind == "steps":
            count = _patch_step_count(n, patch, p)
            sign = 1 if p["direction"] == "up" else -1
            level += sign * count * float(p["rise_m"])
        s += patch.length_m
    end, final = s, level
    # the lowest surface: every level, pits and heightfield dips (bounded by amplitude_m)
    lows = [0.0]
    for _n, patch, _lo, _hi, z0, p, _rng in plans:
        lows.append(z0)
        if patch.kind == "gapped":
            lows.append(z0 - float(p["gap_depth_m"]))
        if patch.kind == "heightfield":
            lows.append(z0 - float(p["amplitude_m"]) - HFIELD_BASE_M)
    lows.append(final)
    floor = min(lows) - MIXED_FLOOR_L * scale.leg_m
    boxes: list[Box] = [frame.box(first - RUN_UP_M, first, -width / 2, width / 2, floor, 0.0),
                        frame.box(end, end + RUN_OUT_M, -width / 2, width / 2, floor, final)]
    fields: list[HeightGrid] = []
    samples = 0
    for n, patch, lo, hi, z0, p, rng in plans:
        key = f"patches[{n}]"
        if patch.kind == "flat":
            boxes.append(frame.box(lo, hi, -width / 2, width / 2, floor, z0))
        elif patch.kind == "steps":
            count = _patch_step_count(n, patch, p)
            rise, run = float(p["rise_m"]), float(p["run_m"])
            sign = 1 if p["direction"] == "up" else -1
            # the first riser at the patch's start, the last tread to its end
            edges = [lo + k * run for k in range(count)] + [hi]
            for k in range(count):
                boxes.append(frame.box(edges[k], edges[k + 1], -width / 2, width / 2, floor,
                                       z0 + sign * (k + 1) * rise))
        elif patch.kind == "blocks":
            boxes.append(frame.box(lo, hi, -width / 2, width / 2, floor, z0))
            nx = max(1, round(patch.length_m / float(p["block_m"])))
            ny = max(1, round(width / float(p["block_m"])))
            _check_boxes(len(boxes) + nx * ny, f"{key}.block_m")
            heights = rng.uniform(0.0, 1.0, (nx, ny)) * float(p["block_height_m"])
            bx, by = patch.length_m / nx, width / ny
            boxes += [frame.box(lo + i * bx, lo + (i + 1) * bx, -width / 2 + j * by,
                                -width / 2 + (j + 1) * by, z0, z0 + heights[i, j])
                      for i in range(nx) for j in range(ny) if heights[i, j] > 0]
        elif patch.kind == "gapped":
            gap, tile = float(p["gap_m"]), float(p["tile_m"])
            bottom = z0 - float(p["gap_depth_m"])
            if bottom > floor:  # the pits' bottom, gap_depth_m below the level
                boxes.append(frame.box(lo, hi, -width / 2, width / 2, floor, bottom))
            if gap > 0:
                _check_boxes(len(boxes) + int(patch.length_m / (gap + tile)) + 2,
                             f"{key}.tile_m")
                # a gap first, then tiles; a piece shorter than a gap at the end is solid
                s = lo
                while s + gap < hi:
                    boxes.append(frame.box(s + gap, min(s + gap + tile, hi), -width / 2,
                                           width / 2, floor, z0))
                    s += gap + tile
            else:
                boxes.append(frame.box(lo, hi, -width / 2, width / 2, floor, z0))
        elif patch.kind == "heightfield":
            res = float(p["resolution_m"])
            samples += (round(patch.length_m / res) + 1) * (round(width / res) + 1)
            if samples > MAX_SAMPLES:  # before any array is drawn
                raise ConfigError([f"world.terrain.{key}.resolution_m: the course's "
                                   f"heightfield patches would need {samples:,} samples; at "
                                   f"most {MAX_SAMPLES:,} are allowed (a coarser resolution "
                                   "or shorter patches)"])
            fields.append(_patch_relief(frame, lo, hi, width, z0, p, rng))
        else:  # pragma: no cover - PATCH_KEYS lists the kinds, the config checks them
            raise AssertionError(patch.kind)
    _check_boxes(len(boxes), "patches")
    params = {**resolved(t, scale), "end_m": end, "final_level_m": final}
    return Ground("mixed", params, floor_z=floor, boxes=tuple(boxes), fields=tuple(fields))


def _patch_step_count(n: int, patch: PatchConfig, p: dict) -> int:
    """The patch's risers: count, else as many as leave every tread run_m long; each riser
    must lie inside the patch."""
    run = float(p["run_m"])
    count = patch.count if patch.count is not None else max(1, int(patch.length_m / run + 1e-9))
    if (count - 1) * run >= patch.length_m:
        raise ConfigError([f"world.terrain.patches[{n}].count: {count} risers {run:g} m apart "
                           f"do not fit in the patch's length_m {patch.length_m:g} m"])
    return count


def _patch_relief(f: _Frame, lo: float, hi: float, width: float, z0: float, p: dict,
                  rng: np.random.Generator) -> HeightGrid:
    """The heightfield kind's relief over the patch (turned to the heading), around the
    patch's level, fading to that level at both ends over FADE_SHARE of its length."""
    length = hi - lo
    local = TerrainConfig(kind="heightfield", size_m=(length, width),
                          resolution_m=float(p["resolution_m"]))
    grid = _relief(local, p, rng)
    ncol = grid.heights.shape[1]
    u = np.linspace(0.0, 1.0, ncol)
    fade = np.clip(np.minimum(u, 1.0 - u) / FADE_SHARE, 0.0, 1.0)
    fade = 0.5 - 0.5 * np.cos(math.pi * fade)  # smooth: no kink where the fade ends
    heights = z0 + grid.heights * fade[None, :]
    mid = f.box(lo, hi, -width / 2, width / 2, 0.0, 0.0).center
    return HeightGrid(heights, (mid[0], mid[1]), (length / 2, width / 2), f.heading)
