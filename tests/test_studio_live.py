"""Live mode: the simulated robot follows the studio's playhead through the session's limited moves — a jump of
the playhead never jumps the robot — plays and pauses, and follows an edit from where it is."""

from __future__ import annotations

import time

import numpy as np

from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.session.session import connect, load_robot
from servotween.controller.studio.live import Live
from servotween.controller.terms import DEG

from _studio import DEMO


def wait(condition, timeout: float = 15.0) -> None:
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.02)


def test_the_robot_follows_the_playhead_by_limited_moves_and_plays_from_there():
    config = load_robot("arm")
    anim = load_animation(DEMO)
    motion = compile_animation(anim)
    live = Live(lambda: connect(config), anim, motion.span)
    try:
        live.seek(1.5)                               # a jump of the playhead from 0 to 1.5 s
        pb = live.playback
        assert pb is not None
        wait(lambda: pb.status.phase == "paused" and pb.status.animation_time == 1.5)
        wait(lambda: pb.measured is not None and np.allclose(pb.measured, motion.sample(1.5) * DEG, atol=0.02))
        live.seek(3.0)                               # sought again: the same playback redirects
        assert live.playback is pb
        wait(lambda: pb.status.animation_time == 3.0 and pb.status.phase == "paused")
        live.play(3.0, 2.0)
        wait(lambda: (pb.status.animation_time or 0) > 3.5)
        live.pause()
        wait(lambda: pb.status.phase == "paused")
        edited = load_animation(DEMO)
        live.follow(edited, motion.span)             # an edit: stopped where it is and started again from there
        assert live.playback is not pb and live.playback is not None
        wait(lambda: live.playback.status.phase == "paused" and live.playback.status.animation_time is not None)
        assert live.playback.status.animation_time > 3.5
    finally:
        live.close()
    result = pb.wait(1)
    telemetry = result.telemetry
    target = np.stack([telemetry[f"{j}.target"] for j in config.joint_names], axis=1)
    speed = np.abs(np.diff(target, axis=0)) * config.rate_hz          # per tick of the control rate
    limits = np.array([config.joint(j).limits.velocity for j in config.joint_names])
    assert np.all(speed <= limits * 1.01), (speed / limits).max()   # the safety filter's output: no jump, ever
