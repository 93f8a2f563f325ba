"""The comparison figure, as in the paper: per object, the grid of initial x goal placements.

Rows are the initial placements and columns the goal placements, each drawn as a thumbnail
of the object standing on the table in that placement. Each cell lists, per planner, the
success rate and the mean planning time of its successful trials; it is shaded green where
dual-arm regrasp succeeds more often than single-arm, purple where less (as in the paper).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .stats import CellStats, verdict

COLOURS = {"single": "#1f4fb4", "dual": "#c0392b", "mixed": "#1e8449"}  # the paper: blue single, red dual
SHADES = {1: "#d5f5e3", -1: "#e8daef", 0: "#ffffff"}  # green: dual better, purple: dual worse
LABELS = {"single": "S", "dual": "D", "mixed": "M"}


def draw_placement(ax, mesh, pose: np.ndarray, colour: str = "#9aa7b8") -> None:
    """A shaded 3-D thumbnail of a mesh in a placement (object frame to placement frame, z up)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    v = np.asarray(mesh.vertices) @ pose[:3, :3].T + pose[:3, 3]
    tri = v[np.asarray(mesh.faces)]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    light = np.array([0.4, -0.5, 0.77])
    base = np.array([int(colour[i:i + 2], 16) / 255 for i in (1, 3, 5)])
    shade = 0.35 + 0.65 * np.abs(n @ (light / np.linalg.norm(light)))  # either winding lights alike
    lo, hi = v.min(0), v.max(0)
    c, r = (lo + hi) / 2, (hi - lo).max() / 2
    # The table first and the object over it: drawn in this order, not depth-sorted.
    ax.computed_zorder = False
    ax.plot_surface(*np.meshgrid([c[0] - 1.3 * r, c[0] + 1.3 * r], [c[1] - 1.3 * r, c[1] + 1.3 * r]),
                    np.full((2, 2), lo[2]), color="#d9c7a7", shade=False)
    ax.add_collection3d(Poly3DCollection(tri, facecolors=shade[:, None] * base, edgecolors="none"))
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(lo[2], lo[2] + 2 * r)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=28, azim=-58)
    ax.set_axis_off()


def comparison_figure(name: str, prepared, grid: list[int], stats: dict[tuple, CellStats], planners,
                      out_stem: Path) -> list[Path]:
    """Draw one object's grid and save it as PNG and SVG (``out_stem`` plus the suffix); the paths."""
    texts, shades = {}, {}
    for i in grid:
        for j in grid:
            single, dual = stats.get((name, i, j, "single")), stats.get((name, i, j, "dual"))
            shades[i, j] = verdict(dual, single) if single is not None and dual is not None else 0
            texts[i, j] = []
            for p in planners:
                s = stats.get((name, i, j, p))
                if s is not None:
                    t = "—" if np.isnan(s.planning_time) else f"{s.planning_time:.2f}s"
                    texts[i, j].append((f"{LABELS[p]} {100 * s.rate:.0f}%  {t}", COLOURS[p]))
    n = next(iter(stats.values())).n if stats else 0
    legend = ", ".join(f"{LABELS[p]} = {p}" for p in planners)
    title = (f"{name}: success rate and mean planning time per task ({n} random-yaw trials per cell)\n"
             f"{legend}; green: dual-arm better than single-arm, purple: worse")
    return grid_figure(prepared, grid, texts, shades, title, out_stem)


def grid_figure(prepared, grid: list[int], texts: dict[tuple, list], shades: dict[tuple, int], title: str,
                out_stem: Path, suffixes=(".png", ".svg")) -> list[Path]:
    """An object's grid of (initial, goal) placement cells with the placements drawn along its edges: per
    cell (i, j) the lines ``texts[i, j]`` as (text, colour) and the shade ``shades[i, j]`` (+1 green, -1
    purple, 0 white). Saved as ``out_stem`` plus each suffix; the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    P = len(grid)
    lines = max((len(v) for v in texts.values()), default=1)
    size = 1.35 + 0.28 * lines
    fig = plt.figure(figsize=(1.2 + size * P, 1.4 + size * P))
    gs = fig.add_gridspec(P + 1, P + 1, width_ratios=[0.8] + [1] * P, height_ratios=[0.8] + [1] * P,
                          wspace=0.05, hspace=0.05)
    for k, p in enumerate(grid):
        for where in ((0, k + 1), (k + 1, 0)):
            ax = fig.add_subplot(gs[where], projection="3d")
            draw_placement(ax, prepared.object.mesh, prepared.placements.poses[p])
            ax.set_rasterized(True)  # keeps the SVG small: the thumbnails are pictures
            ax.set_title(f"{'goal' if where[0] == 0 else 'initial'} {p}", fontsize=8, pad=-2)
    for a, i in enumerate(grid):
        for b, j in enumerate(grid):
            ax = fig.add_subplot(gs[a + 1, b + 1])
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_facecolor(SHADES[shades.get((i, j), 0)])
            for line, (text, colour) in enumerate(texts.get((i, j), [])):
                ax.text(0.5, 0.78 - line * 0.26, text, color=colour, ha="center", va="center", fontsize=9,
                        transform=ax.transAxes, family="monospace")
    fig.suptitle(title, fontsize=10)
    paths = []
    for suffix in suffixes:
        path = Path(str(out_stem) + suffix)
        fig.savefig(path, dpi=110, bbox_inches="tight")
        paths.append(path)
    plt.close(fig)
    return paths
