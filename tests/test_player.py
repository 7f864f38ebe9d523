"""Player: blend-in, speed ramps (pause, resume, speed, stop), loops and joins, late ticks."""

from __future__ import annotations

import numpy as np
import pytest

from servotween.controller.engine.limits import JointLimits
from servotween.controller.document.motion import Motion
from servotween.controller.engine.player import Phase, Player
from servotween.controller.engine.safety import SafetyFilter
from servotween.controller.engine.transition import plan_transition
from servotween.interp import cubic_hermite, quintic_hermite

NAMES = ["base", "shoulder", "elbow"]
LIMITS = JointLimits.build(lower=[-2.0, -2.0, -2.0], upper=[2.0, 2.0, 2.0],
                           velocity=[2.0, 2.0, 3.0], acceleration=[10.0, 10.0, 12.0])
DT = 0.01


def bound(curve, hold=(0.0, 0.0, 0.0), columns=(0, 1, 2)):
    joints = [NAMES[c] for c in columns]
    return Motion(joints, "rad", curve, list(range(len(columns)))).bind(NAMES, np.ones(3), np.array(hold))


def gentle_motion():
    """Keys at rest (quintic), end pose != start pose; accelerations well under 40 % of the limits."""
    x = [0.0, 1.0, 2.0]
    y = np.array([[0.0, 0.3, -0.2], [0.4, 0.1, 0.2], [0.2, -0.2, 0.1]])
    return bound(quintic_hermite(x, y, np.zeros_like(y), np.zeros_like(y)))


def moving_ends_motion():
    """A cubic whose ends have nonzero velocity and acceleration: joins must match all three."""
    x = [0.0, 1.0, 2.0, 3.0]
    y = np.array([[0.0, 0.5, 1.0], [1.0, 0.2, 0.9], [0.3, -0.5, 0.2], [0.5, 0.0, 1.0]])
    m = np.array([[0.2, 0.0, -0.3], [0.0, -0.5, 0.0], [0.1, 0.0, 0.2], [-0.3, 0.2, 0.0]])
    return bound(cubic_hermite(x, y, m))


def play(player, dts, actions=None):
    """Step with the tick lengths ``dts``; ``actions``: tick index -> callable run before that tick."""
    out = []
    for k, dt in enumerate(dts):
        if actions and k in actions:
            actions[k](player)
        out.append(player.step(dt).copy())
    return np.array(out)


def diffs(start, out, dts):
    dts = np.asarray(dts, dtype=float)[:, None]
    c = np.vstack([start, out])
    v = np.diff(c, axis=0) / dts
    acc = np.diff(np.vstack([np.zeros(c.shape[1]), v]), axis=0) / dts
    return v, acc


def within_limits(start, out, dts, share=1.0):
    v, acc = diffs(start, out, dts)
    return (np.all(np.abs(v) <= share * LIMITS.velocity * (1 + 1e-9))
            and np.all(np.abs(acc) <= share * LIMITS.acceleration * (1 + 1e-9)))


# ------------------------------------------------------------------------------------- blend-in
def test_blend_in_from_far_is_within_limits_and_arrives_exactly():
    motion = moving_ends_motion()
    start = np.array([-1.5, 1.8, -1.0])
    p = Player(motion, LIMITS)
    p.start(start)
    T = p.blend_in_duration
    assert T >= 0.05
    out = play(p, [DT] * int(round(T / DT)))
    assert p.phase is Phase.BLEND_IN or p.phase is Phase.EASING_IN
    v, acc = diffs(start, out, [DT] * len(out))
    assert np.all(np.abs(v) <= 0.9 * LIMITS.velocity + 1e-9)
    assert np.all(np.abs(acc) <= 0.9 * LIMITS.acceleration + 0.05)  # finite differences of an exact 90 %
    # The planned curve arrives at the motion's first pose at rest (the motion itself then eases in)...
    first = motion.state(0.0)[0]
    rest = np.zeros(3)
    blend = plan_transition((start, rest, rest), (first, rest, rest), LIMITS.velocity, LIMITS.acceleration)
    assert blend.span[1] == T
    for nu, want in enumerate((first, rest, rest)):
        assert np.allclose(blend(T, nu), want, atol=1e-9)
    # ...is the shortest such curve (1 % shorter breaks 90 % of a limit)...
    short = quintic_hermite([0, 0.99 * T], np.stack([start, first]), np.zeros((2, 3)), np.zeros((2, 3)))
    ve, ae = short.derivative(1).extrema(), short.derivative(2).extrema()
    over_v = np.maximum(np.abs(ve.min), np.abs(ve.max)) > 0.9 * LIMITS.velocity
    over_a = np.maximum(np.abs(ae.min), np.abs(ae.max)) > 0.9 * LIMITS.acceleration
    assert np.any(over_v | over_a)
    # ...and the motion follows on time after its ease-in.
    ease = p.plan.ease_in
    assert ease is not None and p.ease_in_duration == ease.duration
    p.step(T - len(out) * DT + ease.duration + 0.25)
    assert p.phase is Phase.PLAYING
    assert np.allclose(p.step(0.0), motion.position(ease.end + 0.25), atol=1e-12)


def test_no_blend_in_when_already_at_a_resting_start():
    motion = gentle_motion()
    p = Player(motion, LIMITS)
    p.start(motion.position(0.0))
    assert p.blend_in_duration == 0.0 and p.phase is Phase.PLAYING
    assert np.array_equal(p.step(0.1), motion.position(0.1))


def test_blend_in_drives_held_joints_to_their_hold_pose():
    x = [0.0, 1.0]
    y = np.array([[0.0], [0.5]])
    motion = bound(quintic_hermite(x, y, np.zeros_like(y), np.zeros_like(y)), hold=(0.0, 0.7, -0.3),
                   columns=(0,))
    p = Player(motion, LIMITS)
    p.start(np.array([0.0, 0.0, 0.0]))
    assert p.blend_in_duration > 0
    out = play(p, [DT] * 300)
    assert np.allclose(out[-1], [0.5, 0.7, -0.3])


# ------------------------------------------------------------------------------------ speed ramps
@pytest.mark.parametrize("actions", [
    {40: Player.pause, 120: Player.resume},
    {40: Player.toggle_pause, 90: Player.toggle_pause},
    {30: lambda p: p.set_speed(1.6), 100: lambda p: p.set_speed(0.3)},
    {60: Player.stop},
])
def test_controls_make_no_velocity_step(actions):
    motion = gentle_motion()
    start = motion.position(0.0)
    p = Player(motion, LIMITS, ramp_time=0.3)
    p.start(start)
    filt = SafetyFilter(LIMITS, start)
    dts = [DT] * 260
    desired = play(p, dts, actions)
    # The player alone already keeps within the limits (ramp ≤ ½ a on a motion using < 40 %)...
    assert within_limits(start, desired, dts)
    # ...so the filter passes it through unchanged.
    cmds = np.array([filt.apply(d, DT).copy() for d in desired])
    assert np.array_equal(cmds, desired)
    assert filt.events == []


def test_pause_holds_and_resume_continues_where_it_paused():
    motion = gentle_motion()
    p = Player(motion, LIMITS, ramp_time=0.2)
    p.start(motion.position(0.0))
    play(p, [DT] * 50)
    p.pause()
    assert p.phase is Phase.PAUSED
    play(p, [DT] * 40)
    assert p.speed == 0.0 and p.target_speed == 1.0
    assert p.time_in_animation == pytest.approx(50 * DT + 0.1, abs=1e-9)  # the 0.2 s ramp: half of it
    held = p.step(DT).copy()
    tau = p.time_in_animation
    out = play(p, [DT] * 30)
    assert np.all(out == held) and p.time_in_animation == tau
    p.resume()
    play(p, [DT] * 30)
    assert p.speed == 1.0 and p.phase is Phase.PLAYING
    # 0.5 s at full speed, then each 0.2 s ramp (down, up) advances τ by 0.1 s, then 0.1 s at full speed.
    assert p.time_in_animation == pytest.approx(50 * DT + 0.1 + 0.1 + 10 * DT, abs=1e-9)


def test_ramp_rate_respects_the_acceleration_share():
    """A fast motion on low acceleration limits: the speed may change only so fast that q̇·ṡ ≤ a/2."""
    lim = JointLimits.build([-10.0] * 3, [10.0] * 3, [10.0] * 3, [1.0, 1.0, 1.0])
    x = [0.0, 6.0]   # long enough that the pause is over before the motion eases out at its end
    y = np.array([[0.0, 0.0, 0.0], [6.0, 0.0, 0.0]])
    motion = bound(cubic_hermite(x, y, np.array([[1.0, 0, 0], [1.0, 0, 0]])))   # q̇ = 1 rad/s throughout
    p = Player(motion, lim, ramp_time=0.01)
    p.start(motion.position(0.0) + np.array([0.0, 0.0, 0.0]))
    play(p, [DT] * int(round((p.blend_in_duration + p.ease_in_duration) / DT)) + [DT] * 10)
    assert p.phase is Phase.PLAYING
    p.pause()
    speeds = []
    while p.speed > 0:
        p.step(DT)
        speeds.append(p.speed)
    rate = -np.diff(np.r_[1.0, speeds]) / DT
    assert np.all(rate <= 0.5 * 1.0 / 1.0 * (1 + 1e-6))   # ½ a / |q̇| = 0.5 per second, not 1/ramp_time
    assert len(speeds) * DT == pytest.approx(2.0, abs=2 * DT)


def test_stop_during_blend_in_decelerates_to_rest():
    motion = gentle_motion()
    start = np.array([1.8, -1.7, 1.5])
    p = Player(motion, LIMITS)
    p.start(start)
    dts = [DT] * 300
    out = play(p, dts, {int(0.4 * p.blend_in_duration / DT): Player.stop})
    assert p.done and p.phase is Phase.FINISHED
    assert within_limits(start, out, dts)
    v, _ = diffs(start, out, dts)
    assert np.all(v[-100:] == 0.0)                  # at rest, holding
    assert not np.allclose(out[-1], motion.position(0.0))  # it stopped before arriving


def test_stop_while_paused_is_immediate():
    motion = gentle_motion()
    p = Player(motion, LIMITS, ramp_time=0.1)
    p.start(motion.position(0.0))
    play(p, [DT] * 10, {0: Player.pause})
    assert p.speed == 0.0
    p.stop()
    assert p.done


# ---------------------------------------------------------------------------------------- loops
def test_loops_join_smoothly_and_finish_after_n():
    motion = gentle_motion()   # ends at a different pose than it starts
    start = motion.position(0.0)
    p = Player(motion, LIMITS, loops=3)
    p.start(start)
    assert p.join_duration >= 0.05
    total = 3 * motion.span[1] + 2 * p.join_duration
    dts = [DT] * int(total / DT + 20)
    phases, loops = [], []
    out = []
    for dt in dts:
        out.append(p.step(dt).copy())
        phases.append(p.phase)
        loops.append(p.loop)
    out = np.array(out)
    assert within_limits(start, out, dts)
    assert p.done and p.loop == 3
    assert np.array_equal(out[-1], motion.position(motion.span[1]))
    compact = [ph for i, ph in enumerate(phases) if i == 0 or ph is not phases[i - 1]]
    assert compact == [Phase.PLAYING, Phase.JOINING, Phase.PLAYING, Phase.JOINING, Phase.PLAYING, Phase.FINISHED]
    assert sorted(set(loops)) == [1, 2, 3]
    finished = phases.index(Phase.FINISHED)
    assert finished * DT == pytest.approx(total, abs=1.5 * DT)


def test_join_matches_end_and_start_states_of_a_moving_motion():
    motion = moving_ends_motion()
    p = Player(motion, LIMITS, loops=2)
    p.start(motion.position(0.0))
    lo, hi = motion.span
    join = plan_transition(motion.state(hi), motion.state(lo), LIMITS.velocity, LIMITS.acceleration)
    assert join.span[1] == p.join_duration
    for nu, want in enumerate(motion.state(lo)):
        assert np.allclose(join(p.join_duration, nu), want, atol=1e-9)
    for nu, want in enumerate(motion.state(hi)):
        assert np.allclose(join(0.0, nu), want, atol=1e-9)


def test_identical_end_and_start_wrap_directly():
    x = [0.0, 1.0, 2.0]
    y = np.array([[0.0, 0.2, 0.1], [0.5, -0.1, 0.3], [0.0, 0.2, 0.1]])
    motion = bound(quintic_hermite(x, y, np.zeros_like(y), np.zeros_like(y)))
    p = Player(motion, LIMITS, loops=2)
    p.start(motion.position(0.0))
    assert p.join_duration == 0.0
    play(p, [DT] * 250)
    assert p.loop == 2 and p.phase is Phase.PLAYING
    assert np.allclose(p.step(0.0), motion.position(0.5), atol=1e-12)


def test_loop_forever_until_stop():
    motion = gentle_motion()
    p = Player(motion, LIMITS, loops=0, ramp_time=0.2)
    p.start(motion.position(0.0))
    play(p, [0.05] * 400)   # 20 s: several loops
    assert not p.done and p.loop >= 5
    p.stop()
    assert p.phase is Phase.STOPPING
    n = 0
    while not p.done:
        p.step(DT)
        n += 1
        assert n < 100
    assert p.phase is Phase.FINISHED and p.speed == 0.0


# ------------------------------------------------------------------------------------ late ticks
def test_late_ticks_keep_time():
    motion = gentle_motion()
    p = Player(motion, LIMITS)
    p.start(motion.position(0.0))
    dts = [DT, DT, 5 * DT, DT, 3 * DT, DT, 7 * DT, DT, DT, 2 * DT]
    out = play(p, dts)
    assert p.time_in_animation == pytest.approx(sum(dts), abs=1e-12)
    assert np.allclose(out[-1], motion.position(sum(dts)), atol=1e-12)


def test_a_very_late_tick_spans_whole_loops():
    motion = gentle_motion()
    p = Player(motion, LIMITS, loops=4)
    p.start(motion.position(0.0))
    cycle = motion.span[1] + p.join_duration
    p.step(2 * cycle + 0.5)
    assert p.loop == 3 and p.time_in_animation == pytest.approx(0.5, abs=1e-9)
    p.step(100.0)
    assert p.done and p.loop == 4


# ------------------------------------------------------------------------------------ arguments
def test_bad_arguments_raise_value_error():
    motion = gentle_motion()
    for kwargs in (dict(loops=-1), dict(loops=1.5), dict(speed=0.0), dict(speed=float("nan")),
                   dict(ramp_time=-1.0)):
        with pytest.raises(ValueError):
            Player(motion, LIMITS, **kwargs)
    p = Player(motion, LIMITS)
    with pytest.raises(RuntimeError):
        p.step(DT)
    with pytest.raises(ValueError):
        p.set_speed(-2.0)
    with pytest.raises(ValueError):
        p.start(np.zeros(2))
    p.start(np.zeros(3))
    with pytest.raises(ValueError):
        p.step(-DT)


def test_status_properties():
    motion = gentle_motion()
    p = Player(motion, LIMITS, speed=2.0)
    p.start(np.array([0.5, 0.5, 0.5]))
    assert p.phase is Phase.BLEND_IN and p.loop == 1 and p.time_in_animation == 0.0
    assert p.duration == 2.0 and p.speed == 2.0 and p.target_speed == 2.0
    play(p, [DT] * int(p.blend_in_duration / 2 / DT + 10))
    assert p.phase is Phase.PLAYING and 0 < p.time_in_animation < 2.0
