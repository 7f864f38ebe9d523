"""Offscreen video: frames at the video's own simulated frame rate, written as .gif/.mp4, at any size, from any
camera of the model (or the free camera), stamped with a text per frame on request; bad settings refused."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pytest

from servotween.controller.errors import UserError
from servotween.sim.backend import MujocoBackend
from servotween.sim.mjcf import load_model
from servotween.sim.video import VideoSettings, cameras, check_video, check_video_path

ARM = ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper"]


def record(path, seconds=1.0, size=(64, 48), stamp=None, **kwargs) -> MujocoBackend:
    backend = MujocoBackend("builtin", [(n, n) for n in ARM], video=VideoSettings(path, size=size, **kwargs))
    backend.open()
    if stamp is not None:
        backend.recorder.stamp = stamp
    backend.write_goals(np.array([1.2, 0.6, 0.8, 0.3, 0.0, 0.8]))
    for k in range(1, round(seconds * 100) + 1):
        backend.clock.sleep_until(k / 100)
    backend.close()
    return backend


def test_gif_has_one_frame_per_frame_period(tmp_path):
    path = tmp_path / "wave.gif"
    record(path, seconds=1.0, fps=10)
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
        MujocoBackend("builtin", video=VideoSettings(path))
    record(path, seconds=0.2, force=True)
    assert iio.imread(path, index=None).shape[0] == 6  # replaced, 25 fps


def test_bad_video_paths(tmp_path):
    with pytest.raises(UserError, match="unsupported video format '.avi'") as err:
        check_video_path(tmp_path / "x.avi")
    assert err.value.file == str(tmp_path / "x.avi")
    with pytest.raises(UserError, match="no such folder"):
        check_video_path(tmp_path / "nowhere" / "x.gif")


def test_a_size_beyond_the_models_offscreen_buffer_enlarges_it(tmp_path):
    path = tmp_path / "big.mp4"
    backend = record(path, seconds=0.1, size=(1280, 720))               # the bundled models' buffer: 640x480
    assert (backend.model.vis.global_.offwidth, backend.model.vis.global_.offheight) == (1280, 720)
    import imageio.v2

    reader = imageio.v2.get_reader(path)
    assert reader.get_meta_data()["size"] == (1280, 720)                # as asked: not resized to macro blocks
    reader.close()
    odd = tmp_path / "odd.gif"
    record(odd, seconds=0.05, size=(33, 17))
    assert iio.imread(odd, index=None).shape[1:] == (17, 33, 3)         # a GIF takes any size


@pytest.mark.parametrize("size, message", [
    ((0, 0), "video size 0x0: expected a width and height from 16 to 4096 pixels"),
    ((15, 100), "video size 15x100: expected a width and height from 16 to 4096 pixels"),
    ((5000, 100), "video size 5000x100: expected a width and height from 16 to 4096 pixels"),
])
def test_bad_sizes_are_refused_before_anything_runs(tmp_path, size, message):
    with pytest.raises(UserError) as err:
        MujocoBackend("builtin", video=VideoSettings(tmp_path / "x.gif", size=size))
    assert str(err.value) == message
    with pytest.raises(UserError, match="an .mp4 .* needs an even width and height"):
        MujocoBackend("builtin", video=VideoSettings(tmp_path / "x.mp4", size=(641, 480)))
    assert not list(tmp_path.iterdir())


def test_cameras_the_model_has_and_the_free_camera(tmp_path):
    model, _ = load_model("builtin")
    assert cameras(model) == ["overview", "side", "top"]
    at = lambda camera: check_video(VideoSettings(tmp_path / "x.gif", camera=camera), model)[2]   # noqa: E731
    assert at(None) == "overview" and at("side") == "side" and at("free") is None
    with pytest.raises(UserError) as err:
        at("sdie")
    assert str(err.value) == ("camera 'sdie': the model has no such camera (did you mean 'side'?); its cameras: "
                              "overview, side, top, free (free: MuJoCo's free camera, looking at the whole model)")
    # each shows the arm from elsewhere: the last frames differ
    last = {}
    for camera in ("overview", "side", "top", "free"):
        path = tmp_path / f"{camera}.gif"
        record(path, seconds=0.3, camera=camera)
        frames = iio.imread(path, index=None)
        assert frames.std() > 10
        last[camera] = frames[-1].astype(int)
    names = list(last)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert np.abs(last[a] - last[b]).mean() > 5, (a, b)


def test_a_stamp_is_drawn_on_every_frame(tmp_path):
    plain, stamped = tmp_path / "plain.gif", tmp_path / "stamped.gif"
    record(plain, seconds=0.3, size=(160, 120))
    said = []

    def stamp(t):
        said.append(t)
        return f"t = {t:.2f} s"

    record(stamped, seconds=0.3, size=(160, 120), stamp=stamp)
    a, b = iio.imread(plain, index=None).astype(int), iio.imread(stamped, index=None).astype(int)
    assert a.shape == b.shape and len(said) == a.shape[0]                # once per frame, with its sim time
    assert said == pytest.approx([k / 25 for k in range(len(said))], abs=0.011)
    corner, rest = (slice(0, 30), slice(0, 100)), (slice(40, None), slice(None))
    for k in range(a.shape[0]):
        assert np.abs(a[k][corner] - b[k][corner]).mean() > 10          # the text's box in the top left corner
        assert np.abs(a[k][rest] - b[k][rest]).mean() < 2               # nothing else changed (but the palette)
        box, sky = b[k][2:14, 2:40], a[k][2:14, 2:40]                    # where the text's box starts
        assert (sky.max(axis=2) < 40).mean() == 0                          # the sky there, unstamped
        assert (box.max(axis=2) < 40).mean() > 0.4                         # a dark box …
        assert (box.min(axis=2) > 200).sum() > 10                          # … with light text in it
