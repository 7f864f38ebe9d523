"""Offscreen video: frames at the video's own simulated frame rate, written as .gif/.mp4; bad paths refused."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from servotween.controller.errors import UserError
from servotween.sim.backend import MujocoBackend
from servotween.sim.video import check_video_path

ARM = ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper"]


def record(path, seconds=1.0, **kwargs) -> MujocoBackend:
    backend = MujocoBackend("builtin", [(n, n) for n in ARM], video=path, video_size=(64, 48), **kwargs)
    backend.open()
    backend.write_goals(np.array([1.2, 0.6, 0.8, 0.3, 0.0, 0.8]))
    for k in range(1, round(seconds * 100) + 1):
        backend.clock.sleep_until(k / 100)
    backend.close()
    return backend


def test_gif_has_one_frame_per_frame_period(tmp_path):
    path = tmp_path / "wave.gif"
    record(path, seconds=1.0, video_fps=10)
    frames = iio.imread(path, index=None)
    assert frames.shape == (11, 48, 64, 3)  # t = 0, 0.1, …, 1.0 s
    assert iio.immeta(path)["duration"] == 100  # ms per frame
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 1  # the arm moved on screen
    assert frames.std() > 10  # not a blank image


def test_mp4_is_written(tmp_path):
    path = tmp_path / "wave.mp4"
    record(path, seconds=0.5)
    assert path.stat().st_size > 0
    import imageio.v2

    reader = imageio.v2.get_reader(path)
    assert reader.get_meta_data()["fps"] == 30
    assert reader.count_frames() == 16  # 0.5 s at 30 fps, both ends
    reader.close()


def test_existing_file_needs_force(tmp_path):
    path = tmp_path / "old.gif"
    path.write_bytes(b"old")
    with pytest.raises(UserError, match="video file exists; pass --force"):
        MujocoBackend("builtin", video=path)
    record(path, seconds=0.2, force=True)
    assert iio.imread(path, index=None).shape[0] == 6  # replaced, 25 fps


def test_bad_video_paths(tmp_path):
    with pytest.raises(UserError, match="unsupported video format '.avi'") as err:
        check_video_path(tmp_path / "x.avi")
    assert err.value.file == str(tmp_path / "x.avi")
    with pytest.raises(UserError, match="no such folder"):
        check_video_path(tmp_path / "nowhere" / "x.gif")
    backend = MujocoBackend("builtin", video=tmp_path / "big.gif", video_size=(4000, 3000))
    with pytest.raises(UserError, match="offscreen buffer 640x480"):
        backend.open()
