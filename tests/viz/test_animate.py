"""Animation: frame count, frame size and content, and the bob drawn where the trajectory says."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pictures_support import (
    assert_real_image,
    colour_mask,
    course,
    image_array,
    smooth_move,
    synthetic_run,
)
from PIL import Image

from cartpend_ocp.runs import record
from cartpend_ocp.viz import animation

FPS = 10


@pytest.fixture(scope="module")
def scenario():
    return course()


@pytest.fixture(scope="module")
def motion(scenario):
    return smooth_move(scenario, duration=1.2, lift=1.5, label="optimal")


@pytest.fixture(scope="module")
def gif(tmp_path_factory, scenario, motion):
    path = tmp_path_factory.mktemp("animation") / "motion.gif"
    return animation.animate(scenario, motion, path, speed=1.0, fps=FPS)


def test_frame_count_formula():
    assert animation.frame_count(2.0, 1.0, 25) == 51
    assert animation.frame_count(2.0, 0.5, 25) == 101
    assert animation.frame_count(1.01, 1.0, 10) == 12
    with pytest.raises(ValueError, match="positive"):
        animation.frame_count(1.0, 0.0, 25)


def test_frame_times_span_the_trajectory_evenly(motion):
    times = animation.frame_times(motion, speed=2.0, fps=FPS)
    assert times.size == math.ceil(motion.duration / 2.0 * FPS) + 1
    assert times[0] == motion.t[0] and times[-1] == motion.t[-1]
    assert np.allclose(np.diff(times), np.diff(times)[0])


def test_gif_has_the_expected_frames_and_size(gif, motion):
    scene = animation.Scene(course(), motion)
    width, height = scene.figure.canvas.get_width_height()
    with Image.open(gif) as image:
        assert image.format == "GIF"
        assert image.n_frames == animation.frame_count(motion.duration, 1.0, FPS)
        assert image.info["duration"] == pytest.approx(1000 / FPS, abs=10)
    for frame in (0, animation.frame_count(motion.duration, 1.0, FPS) - 1):
        assert_real_image(gif, size=(width, height), frame=frame)


def test_half_speed_doubles_the_frames(tmp_path, scenario, motion):
    short = motion.resample(np.linspace(0, 0.3, 16))
    path = animation.animate(scenario, short, tmp_path / "slow.gif", speed=0.5, fps=FPS)
    with Image.open(path) as image:
        assert image.n_frames == math.ceil(0.3 / 0.5 * FPS) + 1 == 7


@pytest.mark.parametrize("which", ["first", "last"])
def test_bob_drawn_where_the_trajectory_puts_it(gif, scenario, motion, which):
    frames = animation.frame_count(motion.duration, 1.0, FPS)
    frame, state = (0, motion.initial) if which == "first" else (frames - 1, motion.final)
    scene = animation.Scene(scenario, motion)
    scene.render(float(motion.t[frame and -1]))  # lays out the axes as in the GIF
    drawn = _bob_centre(image_array(gif, frame), scene)
    expected = np.array(scenario.model.to_model().bob_position(state))
    pixel = _metres_per_pixel(scene)
    assert np.linalg.norm(drawn - expected) < 0.5 * pixel < 0.002


def test_bob_drawn_where_the_trajectory_puts_it_mid_flight(gif, scenario, motion):
    times = animation.frame_times(motion, 1.0, FPS)
    middle = times.size // 2
    scene = animation.Scene(scenario, motion)
    scene.render(float(times[middle]))
    drawn = _bob_centre(image_array(gif, middle), scene)
    expected = np.array(scenario.model.to_model().bob_position(motion.state_at(times[middle])[0]))
    assert np.linalg.norm(expected - _bob_centre(image_array(gif, 0), scene)) > 0.05  # it moved
    assert np.linalg.norm(drawn - expected) < 0.5 * _metres_per_pixel(scene)


def test_blitted_frames_are_full_redraws(scenario, motion):
    """Background once plus the moving artists gives the pixels of drawing everything."""
    times = motion.t[[0, 30, 55, -1]]
    blitted = [frame.copy() for frame in animation.Scene(scenario, motion).frames(times)]
    scene = animation.Scene(scenario, motion)
    for time, frame in zip(times, blitted, strict=True):
        full = scene.render(float(time)).astype(int)
        assert np.abs(frame.astype(int) - full).max() <= 1


def test_gif_frames_keep_the_rendered_colours(gif, scenario, motion):
    """One shared palette: the middle frame as close to its full render as frame 0 is."""
    times = animation.frame_times(motion, 1.0, FPS)
    scene = animation.Scene(scenario, motion)
    for frame in (0, times.size // 2):
        rendered = scene.render(float(times[frame]))[..., :3].astype(int)
        error = np.abs(image_array(gif, frame).astype(int) - rendered)
        assert error.mean() < 0.5
        assert np.mean(error.max(axis=2) > 24) < 1e-3


def test_rendered_frame_matches_the_gif_frame(gif, scenario, motion):
    scene = animation.Scene(scenario, motion)
    rendered = scene.render(float(motion.t[0]))[..., :3].astype(int)
    stored = image_array(gif, 0).astype(int)
    assert rendered.shape == stored.shape
    assert np.mean(np.abs(rendered - stored)) < 3.0


def test_animate_run_writes_a_gif_in_plots(tmp_path):
    run_dir = synthetic_run(tmp_path / "run")
    path = record.animate_run(run_dir, speed=4.0, fps=5)
    assert path == run_dir / "plots" / "animation.gif"
    with Image.open(path) as image:
        assert image.n_frames == math.ceil(1.6 / 4.0 * 5) + 1
    assert not list((run_dir / "plots").glob(".*partial*"))


def test_command_line_passes_fps_through(tmp_path, capsys):
    from cartpend_ocp.cli.main import main

    run_dir = synthetic_run(tmp_path / "run")
    assert main(["animate", str(run_dir), "--speed", "4", "--fps", "5"]) == 0
    with Image.open(run_dir / "plots" / "animation.gif") as image:
        assert image.n_frames == math.ceil(1.6 / 4.0 * 5) + 1
        assert image.info["duration"] == pytest.approx(1000 / 5, abs=10)
    assert main(["animate", str(run_dir), "--fps", "0"]) == 2
    assert "--fps: must be > 0" in capsys.readouterr().err


def test_mp4_without_ffmpeg_is_refused_clearly(tmp_path, scenario, motion):
    if animation.ffmpeg_available():
        pytest.skip("ffmpeg is installed here")
    with pytest.raises(RuntimeError, match="ffmpeg"):
        animation.animate(scenario, motion, tmp_path / "m.mp4")
    assert not (tmp_path / "m.mp4").exists()


def test_unknown_format_is_refused(tmp_path, scenario, motion):
    with pytest.raises(ValueError, match="gif or .mp4"):
        animation.animate(scenario, motion, tmp_path / "m.avi")


def _bob_centre(pixels: np.ndarray, scene: animation.Scene) -> np.ndarray:
    """Data coordinates [m] of the centroid of the bob-coloured pixels inside the axes.

    (The legend's bob swatch lies outside the axes.)
    """
    height = pixels.shape[0]
    rows, cols = np.nonzero(colour_mask(pixels, animation.BOB_COLOR, tolerance=40))
    display = np.column_stack([cols + 0.5, height - (rows + 0.5)])
    box = scene.ax.bbox
    inside = np.all((display >= [box.x0, box.y0]) & (display <= [box.x1, box.y1]), axis=1)
    assert inside.sum() > 20, "no bob found in the axes"
    return scene.ax.transData.inverted().transform(display[inside].mean(axis=0))


def _metres_per_pixel(scene: animation.Scene) -> float:
    (x0, _), (x1, _) = scene.ax.transData.transform([(0.0, 0.0), (1.0, 0.0)])
    return 1.0 / (x1 - x0)
