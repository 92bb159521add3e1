"""An animated GIF of the fleet converging to its paths and its formation.

Frames are drawn with the Agg renderer into a figure made without pyplot (the
static background once, the moving robots by blitting) and written as a GIF by
Pillow, the library behind matplotlib's Pillow writer (it comes with matplotlib).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image as PILImage

from cpfkit.reports.figures import Trajectory, heading_marker, plot_paths, robot_color

__all__ = ["animation_frames", "write_animation"]

#: Palette size of each GIF frame (GIF allows 256): the few line colours and their
#: anti-aliased edges fit, and the file stays small.
GIF_COLORS = 64


def animation_frames(result: Trajectory, frames: int) -> np.ndarray:
    """Sample indices of the frames: evenly spaced in time, first and last sample included."""
    return np.unique(np.linspace(0, result.t.size - 1, max(2, frames)).round().astype(int))


def write_animation(result: Trajectory, path: str | Path, *, frames: int = 120,
                    fps: int = 20, trail: float = 20.0) -> Path:
    """Write a GIF of the fleet: the paths, each robot as an arrowhead, and its recent trail.

    Parameters
    ----------
    result : Trajectory
    path : path
        The ``.gif`` file to write.
    frames : int
        Number of frames (evenly spaced in time).
    fps : int
        Frames per second of the GIF.
    trail : float
        Length [s] of the trail drawn behind each robot.

    Returns
    -------
    pathlib.Path
    """
    figure = Figure(figsize=(6.4, 5.6), dpi=80, layout="constrained")
    canvas = FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    base = plot_paths(result, ax)
    # The static plot gives the paths and the axis limits; the animation redraws the rest.
    for name, artist in base.artists.items():
        if not name.startswith("path"):
            artist.set_visible(False)
    legend = ax.get_legend()
    if legend is not None:
        legend.remove()
    x, y, psi = (result.series(k) for k in ("x", "y", "psi"))
    trails = [ax.plot([], [], color=robot_color(i), lw=1.2)[0] for i in range(result.n)]
    heads = [ax.plot([], [], ls="none", color=robot_color(i), ms=12, mec="black", mew=0.5)[0]
             for i in range(result.n)]
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top")
    span = max(1, round(trail / result.dt))
    indices = animation_frames(result, frames)

    def draw(k: int) -> list:
        first = max(0, k - span)
        for i in range(result.n):
            trails[i].set_data(x[first:k + 1, i], y[first:k + 1, i])
            heads[i].set_data([x[k, i]], [y[k, i]])
            heads[i].set_marker(heading_marker(psi[k, i]))
        clock.set_text(f"t = {result.t[k]:.1f} s")
        return [*trails, *heads, clock]

    ax.set_title(f"{result.scenario.name}: {result.n} robots")
    draw(int(indices[-1]))
    canvas.draw()
    # Blitting: the axes, the paths and the layout are drawn once; each frame redraws only
    # the trails, the robots and the clock onto a copy of that background.
    figure.set_layout_engine("none")
    moving = [*trails, *heads, clock]
    for artist in moving:
        artist.set_visible(False)
    canvas.draw()
    background = canvas.copy_from_bbox(figure.bbox)
    for artist in moving:
        artist.set_visible(True)
    images = []
    for k in indices:
        canvas.restore_region(background)
        for artist in draw(int(k)):
            ax.draw_artist(artist)
        rgba = np.asarray(canvas.buffer_rgba())
        frame = PILImage.fromarray(rgba[..., :3])
        images.append(frame.quantize(colors=GIF_COLORS, method=PILImage.Quantize.FASTOCTREE))
    out = Path(path)
    images[0].save(out, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000 / fps), loop=0)
    return out
