"""A terrain as a picture that shows its relief and its size (docs/terrain.md's pictures,
`scripts/render_terrains.py`): the rendered robot on it beside a hillshaded top view of the
ground's heights, with height contours, a colour bar in metres and a scale bar."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.colors import LightSource
from matplotlib.figure import Figure

#: The hillshade's light: from the north-west, 35 degrees up (the cartographers' habit).
LIGHT_AZIMUTH_DEG, LIGHT_ALTITUDE_DEG = 315.0, 35.0


def height_grid(ground, center: tuple[float, float], half_m: float, samples: int = 241
                ) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """The ground's top surface (`sim.terrain.Ground.height_at`) on a square grid around
    `center`, rows from -y to +y; and its extent (x0, x1, y0, y1) for imshow."""
    xs = np.linspace(center[0] - half_m, center[0] + half_m, samples)
    ys = np.linspace(center[1] - half_m, center[1] + half_m, samples)
    gx, gy = np.meshgrid(xs, ys)
    z = ground.height_at(gx.ravel(), gy.ravel()).reshape(gx.shape)
    z = np.where(np.isfinite(z), z, np.nan)
    return z, (xs[0], xs[-1], ys[0], ys[-1])


def scale_length(span_m: float) -> float:
    """A round length (1, 2 or 5 x 10^k m) near a fifth of the span, for the scale bar."""
    target = span_m / 5
    power = 10 ** math.floor(math.log10(target))
    return min((m * power for m in (1, 2, 5, 10)), key=lambda v: abs(v - target))


def terrain_figure(image: np.ndarray | None, heights: np.ndarray,
                   extent: tuple[float, float, float, float], *, title: str = "",
                   start: tuple[float, float] | None = None,
                   heading_deg: float | None = None) -> Figure:
    """The render (`image`, when given) beside the hillshaded height map (`heights` over
    `extent`, as `height_grid` gives them), with contours, a colour bar of the height in
    metres, the robot's start and heading, and a scale bar in metres."""
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    panels = 2 if image is not None else 1
    fig = Figure(figsize=(4.2 * panels + 0.8, 3.6), layout="constrained")
    axes = fig.subplots(1, panels, squeeze=False)[0]
    if image is not None:
        axes[0].imshow(image)
        axes[0].set_axis_off()
        axes[0].set_title("the robot on it (rendered)", fontsize=8)
    ax = axes[-1]
    z = np.nan_to_num(heights, nan=float(np.nanmin(heights)) if np.isfinite(heights).any()
                      else 0.0)
    relief = float(np.ptp(z))
    cmap = _cmap()
    dx = (extent[1] - extent[0]) / max(z.shape[1] - 1, 1)
    norm_low, norm_high = float(z.min()), float(z.max()) if relief > 0 else float(z.min()) + 1
    if relief > 0:
        shade = LightSource(azdeg=LIGHT_AZIMUTH_DEG, altdeg=LIGHT_ALTITUDE_DEG)
        rgb = shade.shade(z, cmap=cmap, vert_exag=1.0, dx=dx, dy=dx, blend_mode="soft",
                          vmin=norm_low, vmax=norm_high)
    else:
        rgb = cmap(np.full(z.shape, 0.5))
    ax.imshow(rgb, extent=extent, origin="lower", interpolation="bilinear")
    if relief > 1e-4:
        ax.contour(z, levels=6, extent=extent, origin="lower", colors="k", linewidths=0.4,
                   alpha=0.5)
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    bar = fig.colorbar(ScalarMappable(Normalize(norm_low, norm_high), cmap), ax=ax,
                       shrink=0.85)
    bar.set_label("height (m)", fontsize=8)
    bar.ax.tick_params(labelsize=7)
    if start is not None:
        ax.plot(*start, "o", color="k", mec="w", ms=5, label="start")
        if heading_deg is not None:
            h = math.radians(heading_deg)
            length = 0.12 * (extent[1] - extent[0])
            ax.annotate("", xy=(start[0] + length * math.cos(h), start[1] + length * math.sin(h)),
                        xytext=start, arrowprops={"arrowstyle": "->", "color": "k", "lw": 1.5})
    length = scale_length(extent[1] - extent[0])
    ax.add_artist(AnchoredSizeBar(ax.transData, length, f"{length:g} m", "lower left",
                                  pad=0.4, borderpad=0.5, sep=3, frameon=True, size_vertical=0,
                                  color="k", fontproperties={"size": 7}))
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.set_title(f"from above: relief {relief:.3g} m (hillshade, contours)", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def _cmap():
    """matplotlib's "terrain" without its sea blue: low ground green, high ground pale."""
    from matplotlib import colormaps
    from matplotlib.colors import ListedColormap

    return ListedColormap(colormaps["terrain"](np.linspace(0.25, 0.95, 256)), "land")
