"""Animations stream their frames to the file and refuse more than a documented number.

Regression tests of issue 18: each failed before the fix.
"""

from __future__ import annotations

import gc
import subprocess
import sys

import pytest
from pictures_support import course, smooth_move, synthetic_run
from PIL import Image

from cartpend_ocp.viz import animation


def live_images() -> int:
    return sum(isinstance(o, Image.Image) for o in gc.get_objects())


def test_frames_are_streamed_not_held(tmp_path, monkeypatch):
    """The number of frames alive at once stays small however many the animation has."""
    scenario = course()
    motion = smooth_move(scenario, duration=1.2, label="optimal")
    real = animation.Scene.frames
    seen: list[int] = []

    def watched(self, times):
        for k, frame in enumerate(real(self, times)):
            if k % 8 == 7:
                seen.append(live_images())
            yield frame

    monkeypatch.setattr(animation.Scene, "frames", watched)
    path = animation.animate(scenario, motion, tmp_path / "a.gif", fps=40, dpi=40)
    count = animation.frame_count(motion.duration, 1.0, 40)
    with Image.open(path) as image:
        assert image.n_frames == count
    assert len(seen) >= 5 and max(seen) - min(seen) <= 2, seen


def test_too_many_frames_are_refused_before_any_is_drawn(tmp_path):
    scenario = course()
    motion = smooth_move(scenario, duration=1.2, label="optimal")
    with pytest.raises(animation.TooManyFramesError, match=f"{animation.MAX_FRAMES:,}"):
        animation.animate(scenario, motion, tmp_path / "a.gif", speed=1e-3)
    assert list(tmp_path.iterdir()) == []


def test_the_command_line_refuses_a_slow_motion_past_the_cap_at_once(tmp_path):
    run = synthetic_run(tmp_path / "run")
    command = [sys.executable, "-m", "cartpend_ocp", "animate", str(run), "--speed", "0.001"]
    result = subprocess.run(command, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    (line,) = result.stderr.splitlines()
    assert "--speed" in line and "frames" in line
    assert not (run / "plots").exists()
