"""Player.seek: the playhead moves, the robot never jumps: ramp to rest, a limited move, go on from there."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from servotween.controller.engine.player import Phase, Player

from test_player import DT, LIMITS, diffs, gentle_motion, moving_ends_motion


def run_until(player, predicate, limit=5000):
    out = []
    for _ in range(limit):
        out.append(player.step(DT).copy())
        if predicate(player):
            return np.array(out)
    raise AssertionError("never reached")


def test_seek_while_playing_ramps_down_moves_and_goes_on_from_the_time_sought():
    motion = moving_ends_motion()
    p = Player(motion, LIMITS, loops=0)
    p.start(motion.state(0.0)[0])
    before = run_until(p, lambda q: (q.animation_time or 0) > 2.0)
    start = before[-1]
    assert p.seek(0.5) == 0.5
    during = run_until(p, lambda q: q.phase is Phase.PLAYING and q.speed == 1.0)
    out = np.vstack([before, during])
    v, acc = diffs(motion.state(0.0)[0], out, [DT] * len(out))
    assert np.all(np.abs(v) <= LIMITS.velocity * (1 + 1e-9))
    assert np.all(np.abs(acc) <= LIMITS.acceleration * (1 + 1e-6))
    # It came to rest, moved at rest onto the pose at 0.5 s, and then played on from there.
    rest = np.flatnonzero(np.all(np.abs(v) < 1e-3, axis=1))
    assert rest.size and rest[0] >= len(before)
    assert not np.allclose(start, motion.state(0.5)[0])
    t = p.animation_time
    assert 0.5 < t < 2.0
    np.testing.assert_allclose(during[-1], motion.state(t)[0], atol=1e-12)


def test_seek_while_paused_moves_at_rest_and_stays_paused():
    motion = gentle_motion()
    p = Player(motion, LIMITS, loops=1)
    p.start(motion.state(0.0)[0])
    run_until(p, lambda q: (q.animation_time or 0) > 0.8)
    p.pause()
    run_until(p, lambda q: q.speed == 0.0)
    p.seek(1.7)
    assert p.phase is Phase.SEEKING                        # the robot moves: said so, although paused
    out = run_until(p, lambda q: q.state.segment.name == "MOTION")
    assert p.phase is Phase.PAUSED
    np.testing.assert_allclose(out[-1], motion.state(1.7)[0], atol=1e-12)
    assert p.animation_time == pytest.approx(1.7)
    held = np.array([p.step(DT).copy() for _ in range(50)])   # still paused: it holds there
    np.testing.assert_array_equal(held, np.tile(out[-1], (50, 1)))
    p.resume()
    run_until(p, lambda q: q.done)
    np.testing.assert_allclose(p.step(DT), motion.state(2.0)[0], atol=1e-12)


def test_a_seek_during_a_seek_redirects_the_move_without_a_step():
    motion = gentle_motion()
    p = Player(motion, LIMITS, loops=0)
    p.start(motion.state(0.0)[0])
    p.pause()
    first = run_until(p, lambda q: q.speed == 0.0)
    p.seek(2.0)
    part = np.array([p.step(DT).copy() for _ in range(10)])
    assert p.phase is Phase.SEEKING and p.state.paused
    p.seek(0.3)
    rest = run_until(p, lambda q: q.state.segment.name == "MOTION")
    out = np.vstack([first, part, rest])
    v, acc = diffs(motion.state(0.0)[0], out, [DT] * len(out))
    assert np.all(np.abs(v) <= LIMITS.velocity * (1 + 1e-9))
    assert np.all(np.abs(acc) <= LIMITS.acceleration * (1 + 1e-6))
    np.testing.assert_allclose(out[-1], motion.state(0.3)[0], atol=1e-12)


def test_seek_refuses_a_time_outside_the_motion_and_a_player_not_playing():
    motion = gentle_motion()
    p = Player(motion, LIMITS)
    with pytest.raises(ValueError, match="not playing"):
        p.seek(1.0)
    p.start(motion.state(0.0)[0])
    for bad in (-0.1, 2.5, float("nan"), "1", True):
        with pytest.raises(ValueError, match="within"):
            p.seek(bad)  # type: ignore[arg-type]


def test_on_the_last_pass_a_seek_past_the_ease_out_lands_at_its_start():
    motion = moving_ends_motion()               # ends moving: the last pass eases out
    p = Player(motion, LIMITS, loops=1)
    p.start(motion.state(0.0)[0])
    assert p.plan.ease_out is not None
    start = p.plan.ease_out.start
    assert p.seek(3.0) == pytest.approx(start)
    run_until(p, lambda q: q.done)
    np.testing.assert_allclose(p.step(DT), motion.state(3.0)[0], atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(at=st.integers(5, 400), to=st.floats(0.0, 3.0), again=st.integers(0, 60), to2=st.floats(0.0, 3.0))
def test_seeks_keep_every_step_within_the_limits(at, to, again, to2):
    """From the moment the speed has ramped to 0 on: the seek's moves (one redirected by a second seek) and the
    ramp back up are within the limits. (Ramping the speed down during a loop join or a warp can add to their
    own acceleration, as a pause does; the safety filter has the last word there.)"""
    motion = moving_ends_motion()
    p = Player(motion, LIMITS, loops=0)
    start = motion.state(0.0)[0]
    p.start(start)
    out = []
    at_rest = None
    for k in range(at + 400):
        if k == at:
            p.seek(to)
        if k == at + again:
            p.seek(to2)
        out.append(p.step(DT).copy())
        if at_rest is None and k >= at and p.speed == 0.0:
            at_rest = k
    assert at_rest is not None
    v, acc = diffs(start, np.array(out), [DT] * len(out))
    assert np.all(np.abs(v[at_rest:]) <= LIMITS.velocity * (1 + 1e-9))
    assert np.all(np.abs(acc[at_rest + 1:]) <= LIMITS.acceleration * (1 + 1e-6))
