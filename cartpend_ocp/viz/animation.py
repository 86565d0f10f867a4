"""Animation of a trajectory: cart, rod and bob over the rail among the obstacles.

GIFs are written here, frame by frame, with Pillow's encoder (no external program needed), MP4
with matplotlib's :class:`~matplotlib.animation.FFMpegWriter` only where ffmpeg is installed.
Frames are spaced evenly over the trajectory, ``ceil(duration / speed * fps) + 1`` of them, so
the first shows the start, the last the final state, and playback at ``fps`` runs at ``speed``
times real time (to within a frame). At most :data:`MAX_FRAMES` frames are made: more raise
:class:`TooManyFramesError` before any is drawn.

A GIF's frames are blitted: the static figure (rail, obstacles, paths, legend, axes) is drawn
once, and each frame restores that background and draws over it only the artists from the first
moving one on, in the axes' own drawing order, so every frame has the pixels of a full redraw.
Each frame is streamed to the file as it is drawn (only the rectangle that changed since the
previous one), so memory does not grow with the number of frames.
"""

from __future__ import annotations

import math
import os
import struct
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from operator import attrgetter
from pathlib import Path
from typing import Any, BinaryIO

import matplotlib as mpl
import numpy as np
from matplotlib.animation import FFMpegWriter, writers
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import FancyArrowPatch, Rectangle
from PIL import GifImagePlugin, Image

from cartpend_ocp.physics.dense import dense_times, tabulated
from cartpend_ocp.physics.trajectory import Trajectory
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.viz.geometry import bob_path, draw_scene, geometry_limits
from cartpend_ocp.viz.style import RC, new_figure, trajectory_style

BOB_COLOR = "#e41a1c"
"""The bob's colour; used by nothing else in the frame, so tests can find the bob by it."""
BOB_RADIUS = 0.018
"""Drawn radius of the bob [m]."""
CART_SIZE = (0.09, 0.045)
"""Drawn width and height of the cart [m]."""
FORCE_COLOR = "#1a9850"
GHOST_COLOR = "#404040"
"""The ghost's rod and bob outline."""
ARROW_LENGTH = 0.25
"""Arrow length [m] drawn for the trajectory's peak force (the number is in the corner)."""


MAX_FRAMES = 3000
"""Most frames of one animation (two minutes at 25 frames per second; drawing takes some
20 ms a frame here): a slower ``speed`` or higher ``fps`` raises :class:`TooManyFramesError`."""


class TooManyFramesError(ValueError):
    """An animation of more than :data:`MAX_FRAMES` frames was asked for."""


def frame_count(duration: float, speed: float = 1.0, fps: float = 25) -> int:
    """Number of frames, ``ceil(duration / speed * fps) + 1``.

    Raises
    ------
    ValueError
        For a ``speed`` or ``fps`` that is not a positive number.
    TooManyFramesError
        Past :data:`MAX_FRAMES` frames.
    """
    if not (speed > 0 and fps > 0 and math.isfinite(fps)):
        raise ValueError(f"speed ({speed:g}) and fps ({fps:g}) must be positive")
    frames = duration / speed * fps
    if not frames < MAX_FRAMES:  # also an overflow to inf
        raise TooManyFramesError(
            f"{duration:.3g} s at speed {speed:g} and {fps:g} frames per second makes "
            f"{frames:,.0f} frames, more than the {MAX_FRAMES:,} an animation may have"
        )
    return math.ceil(frames - 1e-9) + 1


def frame_times(trajectory: Trajectory, speed: float = 1.0, fps: float = 25) -> np.ndarray:
    """Trajectory times [s] shown in the frames, evenly spaced from start to end."""
    count = frame_count(trajectory.duration, speed, fps)
    return np.linspace(trajectory.t[0], trajectory.t[-1], count)


class Scene:
    """A figure of the rig that can be moved to any time of a trajectory.

    Parameters
    ----------
    scenario : rail, obstacles and the model's rod length.
    trajectory : the motion shown.
    others : further trajectories whose bob paths are drawn faintly for comparison.
    speed : shown in the time stamp when not 1.
    dpi : resolution; the figure is 9 in wide.
    ghost : a trajectory whose rod and bob move faintly beside the one shown, at the same
        time (a plan beside a run that tracks it); it rests at its end after it.
    """

    def __init__(
        self,
        scenario: Scenario,
        trajectory: Trajectory,
        others: Sequence[Trajectory] = (),
        *,
        speed: float = 1.0,
        dpi: float = 100,
        ghost: Trajectory | None = None,
    ) -> None:
        self.scenario = scenario
        self.trajectory = trajectory
        self.speed = speed
        self.ghost = ghost
        xlim, ylim = geometry_limits(scenario, [trajectory], margin=0.09)
        aspect = (ylim[1] - ylim[0]) / (xlim[1] - xlim[0])
        with mpl.rc_context(RC):
            self.figure = new_figure(9, 9 * aspect * 0.93 + 1.5, dpi=dpi, layout=None)
            self.ax: Axes = self.figure.add_subplot()
            self._build(xlim, ylim, others)
            self._fit_above_legend()
        self.decimals = 2

    def _build(
        self, xlim: tuple[float, float], ylim: tuple[float, float], others: Sequence[Trajectory]
    ) -> None:
        ax = self.ax
        draw_scene(ax, self.scenario, xlim, ylim)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        for index, other in enumerate(others):
            style = trajectory_style(other, index + 1)
            path = bob_path(self.scenario, other.state_at(dense_times(other)))
            ax.plot(
                *path.T,
                color=style["color"],
                linestyle=style["linestyle"],
                alpha=0.5,
                linewidth=1.2,
                label=f"{style['label']} bob path",
            )
        self._ghost_parts = self._build_ghost() if self.ghost is not None else ()
        style = trajectory_style(self.trajectory)
        self._trace_t = dense_times(self.trajectory)
        self._trace_bob = bob_path(self.scenario, self.trajectory.state_at(self._trace_t))
        self.trace = ax.plot(
            [], [], color=style["color"], linewidth=1.8, label=f"{style['label']} bob path so far"
        )[0]
        width, height = CART_SIZE
        self.cart = Rectangle((0, 0), width, height, facecolor="#2b2b2b", zorder=8)
        ax.add_patch(self.cart)
        self.rod = ax.plot([], [], color="black", linewidth=2.5, zorder=9)[0]
        self.bob = CirclePatch(
            (0, 0), BOB_RADIUS, facecolor=BOB_COLOR, edgecolor=BOB_COLOR, zorder=12, label="bob"
        )
        ax.add_patch(self.bob)
        self.arrow = FancyArrowPatch(
            (0, 0),
            (0, 0),
            arrowstyle="-|>",
            mutation_scale=18,
            color=FORCE_COLOR,
            linewidth=2.5,
            zorder=10,
        )
        ax.add_patch(self.arrow)
        self.stamp = _corner_text(ax)
        self.force_text = _corner_text(ax, color=FORCE_COLOR)
        self.peak_force = max(float(np.max(np.abs(self.trajectory.force))), 1e-9)
        self.figure.legend(*ax.get_legend_handles_labels(), loc="lower center", ncol=4, fontsize=9)
        ax.set_title(f"{self.scenario.name}: {style['label']} trajectory")

    def _build_ghost(self) -> tuple[Artist, Artist]:
        """The ghost's rod and bob: dashed, and a ring about the bob, over the moving rig."""
        label = trajectory_style(self.ghost)["label"]
        rod = self.ax.plot([], [], color=GHOST_COLOR, linewidth=1.5, linestyle="--", zorder=13)[0]
        bob = CirclePatch(
            (0, 0),
            1.5 * BOB_RADIUS,
            facecolor="none",
            edgecolor=GHOST_COLOR,
            linewidth=1.5,
            zorder=13,
            label=f"{label} at the same time",
        )
        self.ax.add_patch(bob)
        return rod, bob

    def _show_ghost(self, time: float) -> None:
        state = self.ghost.state_at(min(time, self.ghost.t[-1]))[0]
        bob = bob_path(self.scenario, state[None, :])[0]
        rod, circle = self._ghost_parts
        rod.set_data([state[0], bob[0]], [0, bob[1]])
        circle.set_center(tuple(bob))

    def _fit_above_legend(self) -> None:
        """Lay the axes out in the space the legend (at the bottom) leaves free."""
        figure = self.figure
        figure.canvas.draw()
        legend = figure.legends[0].get_window_extent().height / figure.dpi
        figure.tight_layout(rect=(0, (legend + 0.1) / figure.get_figheight(), 1, 1))

    def show(self, time: float) -> None:
        """Move the cart, rod, bob, trace, force arrow and time stamp to ``time`` [s]."""
        trajectory = self.trajectory
        state = trajectory.state_at(time)[0]
        x = state[0]
        bob = bob_path(self.scenario, state[None, :])[0]
        width, height = CART_SIZE
        self.cart.set_xy((x - width / 2, -height / 2))
        self.rod.set_data([x, bob[0]], [0, bob[1]])
        self.bob.set_center(tuple(bob))
        past = self._trace_bob[self._trace_t < time]
        self.trace.set_data(*np.vstack([past, bob]).T)
        self._show_force(x, float(trajectory.force_at(time)))
        if self.ghost is not None:
            self._show_ghost(time)
        elapsed = time - trajectory.t[0]
        suffix = "" if self.speed == 1 else f"  (speed ×{self.speed:g})"
        self.stamp.set_text(
            f"t = {elapsed:.{self.decimals}f} s / {trajectory.duration:.2f} s{suffix}"
        )

    def _show_force(self, x: float, force: float) -> None:
        """An arrow from the cart's side along the rail, and the force in the corner."""
        length = ARROW_LENGTH * force / self.peak_force
        side = x + math.copysign(CART_SIZE[0] / 2, force)
        self.arrow.set_positions((side, 0.0), (side + length, 0.0))
        self.arrow.set_visible(abs(length) > 0.1 * CART_SIZE[0])
        shown = round(force, 1) + 0.0  # no "-0.0"
        limit = self.scenario.limits.force
        self.force_text.set_text(f"\nF = {shown:+.1f} N  (limit ±{limit:g} N)")

    def render(self, time: float) -> np.ndarray:
        """The frame at ``time`` as an RGBA array (rows from the top), at the figure's dpi."""
        self.show(time)
        canvas = self.figure.canvas
        canvas.draw()
        return np.asarray(canvas.buffer_rgba()).copy()

    def frames(self, times: Sequence[float]) -> Iterator[np.ndarray]:
        """The frames at ``times`` [s], blitted onto a background drawn once.

        Yields (H, W, 4) RGBA arrays, the same pixels :meth:`render` gives. Each is a view of
        the canvas, valid until the next one is asked for: copy it to keep it.
        """
        canvas = self.figure.canvas
        overlay = self._overlay()
        with _animated(overlay):
            canvas.draw()  # everything but the overlay
        background = canvas.copy_from_bbox(self.figure.bbox)
        for time in times:
            self.show(float(time))
            canvas.restore_region(background)
            for artist in overlay:
                self.ax.draw_artist(artist)
            yield np.asarray(canvas.buffer_rgba())

    def _overlay(self) -> list[Artist]:
        """The axes' artists from the first moving one on, in the order the axes draws them.

        Static artists drawn above a moving one (the goal marker above the trace, the spines,
        the title) are drawn again over it in every frame, as a full redraw would. The figure's
        legend, below the axes, stays in the background.
        """
        moving = (self.trace, self.cart, self.rod, self.bob, self.arrow)
        moving += (self.stamp, self.force_text, *self._ghost_parts)
        children = [a for a in self.ax.get_children() if a is not self.ax.patch]
        ordered = sorted(children, key=attrgetter("zorder"))  # stable, as in Axes.draw
        first = min(ordered.index(artist) for artist in moving)
        return ordered[first:]


def animate(
    scenario: Scenario,
    trajectory: Trajectory,
    path: str | Path,
    *,
    speed: float = 1.0,
    fps: float = 25,
    others: Sequence[Trajectory] = (),
    dpi: float = 100,
    ghost: Trajectory | None = None,
) -> Path:
    """Write an animation of ``trajectory`` to ``path`` (``.gif``, or ``.mp4`` with ffmpeg).

    Parameters
    ----------
    scenario : rail, obstacles, model.
    trajectory : the motion shown.
    path : output file; its suffix picks the format. Written atomically.
    speed : playback speed relative to real time (0.5 is half speed).
    fps : frames per second of playback.
    others : trajectories whose bob paths are drawn faintly for comparison.
    dpi : resolution (the figure is 9 in wide).
    ghost : a trajectory shown moving faintly beside it (:class:`Scene`).

    Returns
    -------
    The path written; it holds :func:`frame_count` frames.
    """
    path = Path(path)
    _check_format(path.suffix.lower())
    times = frame_times(trajectory, speed, fps)
    trajectory = tabulated(trajectory, times)  # every frame's state in one evaluation
    if ghost is not None:
        ghost = tabulated(ghost, np.minimum(times, ghost.t[-1]))
    scene = Scene(scenario, trajectory, others, speed=speed, dpi=dpi, ghost=ghost)
    scene.decimals = _decimals(times)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.stem}.partial{path.suffix}")
    if path.suffix.lower() == ".gif":
        _write_gif(scene, times, partial, fps)
    else:
        _write_mp4(scene, times, partial, fps)
    os.replace(partial, path)
    return path


def ffmpeg_available() -> bool:
    """True where matplotlib finds an ffmpeg executable."""
    return writers.is_available("ffmpeg")


def _check_format(suffix: str) -> None:
    if suffix == ".mp4" and not ffmpeg_available():
        raise RuntimeError("mp4 needs ffmpeg, which is not installed; use --format gif")
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"unknown animation format '{suffix}': use .gif or .mp4")


def _write_gif(scene: Scene, times: np.ndarray, path: Path, fps: float) -> None:
    """The blitted frames as a looping GIF, each shown ``1 / fps`` s (whole hundredths).

    All frames share one palette (:class:`_Palette`), made from the first, middle and last;
    each is written as it is drawn (:class:`_GifStream`).
    """
    samples = [np.array(frame) for frame in scene.frames(times[[0, times.size // 2, -1]])]
    palette = _Palette(samples)
    delay = max(1, int(100 / fps + 1e-9))
    with path.open("wb") as file:
        gif = _GifStream(file, palette.flat, delay)
        for pixels in scene.frames(times):
            gif.add(palette.indices(pixels))
        gif.close()


class _GifStream:
    """A looping GIF written frame by frame: each the rectangle that changed since the last.

    Within it, the pixels that did not change are transparent (palette index
    :data:`_Palette.CLEAR`), so the frame before shows through and the frame compresses well.

    Parameters
    ----------
    file : the binary file written to.
    palette : the global palette, 256 RGB triples (768 values).
    delay : how long each frame is shown [1/100 s].
    """

    LOOP = b"!\xff\x0bNETSCAPE2.0\x03\x01\x00\x00\x00"
    """The application extension that makes viewers loop the animation for ever."""

    def __init__(self, file: BinaryIO, palette: Sequence[int], delay: int) -> None:
        self.file, self.palette, self.delay = file, bytes(palette[:768]).ljust(768, b"\0"), delay
        self.previous: np.ndarray | None = None

    def add(self, index: np.ndarray) -> None:
        """Append the frame of palette indices ``index`` (H, W) uint8."""
        if self.previous is None:
            height, width = index.shape
            screen = struct.pack("<HHBBB", width, height, 0xF7, 0, 0)  # 256-colour table
            self.file.write(b"GIF89a" + screen + self.palette + self.LOOP)
            box = (0, 0, width, height)
        else:
            box = _changed_box(self.previous, index)
        left, top, right, bottom = box
        part = index[top:bottom, left:right].copy()
        if self.previous is not None:
            part[part == self.previous[top:bottom, left:right]] = _Palette.CLEAR
        flags = 1 << 2 | 1  # keep this frame under the next; CLEAR is transparent
        control = struct.pack("<BBBBHBB", 0x21, 0xF9, 4, flags, self.delay, _Palette.CLEAR, 0)
        image = Image.fromarray(part, mode="P")
        self.file.write(control + b"".join(GifImagePlugin.getdata(image, offset=(left, top))))
        self.previous = index

    def close(self) -> None:
        """End the file (its trailer)."""
        self.file.write(b";")


def _changed_box(before: np.ndarray, after: np.ndarray) -> tuple[int, int, int, int]:
    """(left, top, right, bottom) of the pixels that differ; one pixel where none does."""
    changed = before != after
    rows, cols = np.flatnonzero(changed.any(axis=1)), np.flatnonzero(changed.any(axis=0))
    if rows.size == 0:
        return (0, 0, 1, 1)
    return (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)


class _Palette:
    """One 256-colour palette for every frame, and each pixel's nearest colour in it.

    The palette is Pillow's median cut of sample frames into 255 colours (what Pillow would
    make of a single frame), index :data:`CLEAR` left for the GIF's transparency. Pixels are
    mapped through a table over all 2**24 colours (32 MB), filled in as colours turn up (a few
    thousand in a whole animation): a frame costs a lookup, not a quantization, and the static
    background keeps its palette indices from frame to frame, so each GIF frame stores only the
    part that moved.

    Parameters
    ----------
    samples : (H, W, 4) RGBA frames (their alpha is ignored).
    """

    UNKNOWN = 256
    CLEAR = 255
    """The palette index no pixel maps to: transparent in every frame but the first."""

    def __init__(self, samples: Sequence[np.ndarray]) -> None:
        mosaic = Image.fromarray(np.vstack([sample[..., :3] for sample in samples]))
        adaptive = mosaic.convert("P", palette=Image.Palette.ADAPTIVE, colors=self.CLEAR)
        self.colours = np.array(adaptive.getpalette(), dtype=np.int64).reshape(-1, 3)
        self.colours = self.colours[: self.CLEAR]
        self.flat = [int(v) for v in self.colours.ravel()]
        self._table = np.full(1 << 24, self.UNKNOWN, dtype=np.uint16)

    def indices(self, rgba: np.ndarray) -> np.ndarray:
        """The palette index (H, W) uint8 of each pixel of the (H, W, 4) RGBA frame."""
        keys = rgba.view("<u4")[..., 0] & 0xFFFFFF  # r + g << 8 + b << 16
        index = self._table[keys]
        unknown = index == self.UNKNOWN
        if unknown.any():
            self._learn(np.unique(keys[unknown]))
            index = self._table[keys]
        return index.astype(np.uint8)

    def _learn(self, keys: np.ndarray) -> None:
        """Enter the nearest palette colour (least squared RGB distance) of each new colour."""
        rgb = np.column_stack([keys & 0xFF, (keys >> 8) & 0xFF, keys >> 16]).astype(np.int64)
        colours = self.colours
        distance = (colours**2).sum(axis=1) - 2 * rgb @ colours.T  # less |rgb|^2, per row
        self._table[keys] = distance.argmin(axis=1)


def _write_mp4(scene: Scene, times: np.ndarray, path: Path, fps: float) -> None:
    """Every frame drawn in full and piped to ffmpeg by matplotlib."""
    writer = FFMpegWriter(fps=fps)
    with writer.saving(scene.figure, str(path), scene.figure.dpi):
        for time in times:
            scene.show(float(time))
            writer.grab_frame()


@contextmanager
def _animated(artists: Sequence[Artist]) -> Iterator[None]:
    """Leave ``artists`` out of ``canvas.draw()`` inside the block."""
    before = [artist.get_animated() for artist in artists]
    for artist in artists:
        artist.set_animated(True)
    try:
        yield
    finally:
        for artist, animated in zip(artists, before, strict=True):
            artist.set_animated(animated)


def _decimals(times: np.ndarray) -> int:
    """Decimals of the time stamp that tell consecutive frames apart.

    Pillow merges identical consecutive GIF frames, so every frame must differ somewhere.
    """
    if times.size < 2:
        return 2
    step = float(times[1] - times[0])
    return max(2, math.ceil(-math.log10(step) - 1e-12))


def _corner_text(ax: Axes, **style: Any) -> Any:
    """An empty text in the axes' upper left corner, monospaced, above the moving parts."""
    return ax.text(
        0.01,
        0.97,
        "",
        transform=ax.transAxes,
        ha="left",
        va="top",
        fontsize=12,
        family="monospace",
        zorder=11,
        **style,
    )
