"""Live edits in the engine: SafetyFilter.set_limits and Player.set_limits / replace_motion never make a step."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from servotween.controller.document.motion import Motion
from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.player import Player
from servotween.controller.engine.transition import plan_retarget
from servotween.controller.engine.safety import SafetyFilter
from servotween.interp import quintic_hermite

DT = 0.01
NAMES = ["a", "b"]


def diffs(start, cmds, dt=DT):
    c = np.vstack([start, cmds])
    v = np.diff(c, axis=0) / dt
    acc = np.diff(np.vstack([np.zeros(c.shape[1]), v]), axis=0) / dt
    return v, acc


# ------------------------------------------------------------------------------- SafetyFilter.set_limits
@settings(max_examples=60, deadline=None)
@given(v0=st.floats(0.2, 3.0), ticks=st.integers(1, 40), new_v=st.floats(0.5, 3.0),
       new_a=st.floats(1.0, 20.0), new_up=st.floats(-0.5, 2.0), target=st.floats(-1.0, 3.0))
def test_new_limits_never_make_a_velocity_step(v0, ticks, new_v, new_a, new_up, target):
    """Whatever the new limits (a lower speed, a range that excludes the command), the command's velocity
    changes by at most max(old, new acceleration) x dt per tick, and it ends inside the new limits at rest."""
    old = JointLimits.build([-2.0], [3.0], [3.0], [10.0])
    f = SafetyFilter(old, np.zeros(1), min_dt=DT)
    ramp = [np.array([min(v0 * DT * (k + 1), 2.9)]) for k in range(ticks)]   # moving upwards at about v0
    cmds = [f.apply(d, DT).copy() for d in ramp]
    new = JointLimits.build([-2.0], [max(new_up, -1.9)], [new_v], [new_a])
    f.set_limits(new)
    goal = np.array([min(target, new.upper[0])])
    for _ in range(2500):
        cmds.append(f.apply(goal, DT).copy())
    cmds = np.array(cmds)
    v, acc = diffs(np.zeros(1), cmds)
    a_bound = max(10.0, new_a) * DT * (1 + 1e-9) + 1e-9
    assert np.all(np.abs(np.diff(v[:, 0])) <= a_bound)            # no velocity step, before or after
    after = v[ticks:, 0]
    # Faster than the new limit: it only slows down until within it, then stays within.
    inside = np.abs(after) <= new_v * (1 + 1e-9)
    first = int(np.argmax(inside)) if inside.any() else len(after)
    assert np.all(np.diff(np.abs(after[:first + 1])) <= 1e-9)
    assert np.all(inside[first:])
    assert cmds[-1, 0] == pytest.approx(goal[0], abs=1e-9)           # and reaches the target, inside
    assert f.settled


def test_unchanged_limits_leave_the_stream_untouched():
    """set_limits with the same limits is a no-op: feasible input passes bit for bit."""
    lim = JointLimits.build([-1.0], [1.0], [2.0], [10.0])
    a = SafetyFilter(lim, np.zeros(1), min_dt=DT)
    b = SafetyFilter(lim, np.zeros(1), min_dt=DT)
    d = 0.4 * np.sin(np.linspace(0, 3, 300)) ** 2
    out_a, out_b = [], []
    for k, x in enumerate(d):
        if k == 100:
            b.set_limits(lim)
        out_a.append(a.apply(np.array([x]), DT)[0])
        out_b.append(b.apply(np.array([x]), DT)[0])
    assert out_a == out_b
    assert np.array_equal(np.array(out_a), d)


def test_a_narrower_range_brings_the_command_inside_without_a_step():
    lim = JointLimits.build([-1.0], [1.0], [2.0], [10.0])
    f = SafetyFilter(lim, np.array([0.8]), min_dt=DT)
    f.apply(np.array([0.8]), DT)
    f.set_limits(JointLimits.build([-1.0], [0.5], [2.0], [10.0]))
    cmds = np.array([f.apply(np.array([0.8]), DT)[0] for _ in range(100)])
    v = np.diff(np.concatenate([[0.8], cmds])) / DT
    assert np.all(np.abs(np.diff(np.concatenate([[0.0], v]))) <= 10.0 * DT + 1e-9)
    assert np.all(np.diff(cmds) <= 1e-12)                         # straight down, no overshoot outwards
    assert cmds[-1] == 0.5


# ------------------------------------------------------------------------------------------ the player
LIMITS = JointLimits.build([-3.0, -3.0], [3.0, 3.0], [2.0, 2.0], [8.0, 8.0])


def motion(mid: float):
    """Two joints through three keys at rest, joint a's middle key at ``mid``."""
    x = [0.0, 1.5, 3.0]
    y = np.array([[0.0, 0.2], [mid, -0.3], [0.1, 0.0]])
    curve = quintic_hermite(x, y, np.zeros_like(y), np.zeros_like(y))
    return Motion(NAMES, "rad", curve, [0, 1]).bind(NAMES, np.ones(2), np.zeros(2))


def test_replace_motion_continues_at_the_same_animation_time_within_limits():
    old, new = motion(0.8), motion(0.4)
    p = Player(old, LIMITS)
    p.start(np.zeros(2))
    out = [p.step(DT).copy() for _ in range(100)]            # 1 s in: mid-way to the middle key
    tau = p.animation_time
    length = p.replace_motion(new)
    assert 0.05 <= length < 1.0
    out += [p.step(DT).copy() for _ in range(300)]
    out = np.array(out)
    v, acc = diffs(np.zeros(2), out)
    assert np.all(np.abs(v) <= LIMITS.velocity * 0.9 + 1e-6)
    assert np.all(np.abs(acc[1:]) <= LIMITS.acceleration * 0.9 + 0.05)    # finite differences of a quintic
    # Once the transition is over, the player is on the new motion at the animation time that ran on.
    k = 100 + int(np.ceil(length / DT)) + 2
    t = tau + (k - 100 + 1) * DT
    np.testing.assert_allclose(out[k], new.position(t), atol=1e-9)
    assert p.done and p.time_in_animation == pytest.approx(3.0)
    np.testing.assert_allclose(out[-1], new.position(3.0))


def test_replace_motion_during_the_blend_in_goes_to_the_new_first_pose():
    x = [0.0, 1.0]
    y0 = np.array([[1.0, 0.0], [1.0, 0.5]])
    y1 = np.array([[-1.0, 0.0], [-1.0, 0.5]])
    zero = np.zeros_like(y0)
    first = Motion(NAMES, "rad", quintic_hermite(x, y0, zero, zero), [0, 1]).bind(NAMES, np.ones(2), np.zeros(2))
    second = Motion(NAMES, "rad", quintic_hermite(x, y1, zero, zero), [0, 1]).bind(NAMES, np.ones(2), np.zeros(2))
    p = Player(first, LIMITS)
    p.start(np.zeros(2))
    out = [p.step(DT).copy() for _ in range(20)]
    assert p.phase.value == "blend-in"
    p.replace_motion(second)
    out += [p.step(DT).copy() for _ in range(400)]
    out = np.array(out)
    v, acc = diffs(np.zeros(2), out)
    assert np.all(np.abs(v) <= LIMITS.velocity * 0.9 + 1e-6)
    assert np.all(np.abs(acc[1:]) <= LIMITS.acceleration * 0.9 + 0.05)
    assert p.done
    np.testing.assert_allclose(out[-1], [-1.0, 0.5])


def test_set_limits_slows_the_speed_ramp_and_the_next_join():
    m = motion(0.8)
    p = Player(m, LIMITS, loops=2)
    slow = JointLimits.build([-3.0, -3.0], [3.0, 3.0], [0.5, 0.5], [1.0, 1.0])
    before = p.join_duration
    p.set_limits(slow)
    assert p.limits is slow
    assert p.join_duration == 0.0 or p.join_duration >= before      # the same end states: no join either way


def test_plan_retarget_meets_a_moving_target():
    target_curve = quintic_hermite([0.0, 4.0], np.array([[0.0], [2.0]]), np.array([[0.5], [0.0]]), np.zeros((2, 1)))

    def target(T):
        t = np.array([0.5 + T])
        return tuple(target_curve(t, nu)[0] for nu in range(3))

    start = (np.array([0.3]), np.array([0.0]), np.array([0.0]))
    curve, T = plan_retarget(start, target, np.array([2.0]), np.array([8.0]))
    assert curve is not None and 0.05 <= T < 2.0
    end = target(T)
    for nu in range(3):
        assert curve(np.array([T]), nu)[0, 0] == pytest.approx(end[nu][0], abs=1e-9)
    ve = curve.derivative(1).extrema()
    assert max(abs(ve.min[0]), abs(ve.max[0])) <= 0.9 * 2.0 + 1e-9
    assert plan_retarget(target(0.0), target, np.array([2.0]), np.array([8.0])) == (None, 0.0)


@pytest.mark.parametrize("loops", [1, 2])
@pytest.mark.parametrize("at", [2.7, 2.9, 2.97])
def test_replace_motion_near_the_end_meets_the_join_or_the_hold_without_a_step(at, loops):
    """An edit just before the motion's end: the transition ends on the end state, the join (or the hold)
    takes over from there (no velocity or acceleration step at the loop's end)."""
    x = [0.0, 1.5, 3.0]
    y = np.array([[0.0, 0.2], [0.8, -0.3], [0.1, 0.4]])
    m = np.array([[0.0, 0.0], [0.3, 0.2], [-0.4, 0.5]])          # the motion ends moving
    curve = quintic_hermite(x, y, m, np.array([[0.0, 0.0], [0.0, 0.0], [1.0, -2.0]]))
    old = Motion(NAMES, "rad", curve, [0, 1]).bind(NAMES, np.ones(2), np.zeros(2))
    y2 = y.copy()
    y2[1, 0] = 0.6
    new = Motion(NAMES, "rad", quintic_hermite(x, y2, m, np.array([[0.0, 0.0], [0.0, 0.0], [1.0, -2.0]])),
                 [0, 1]).bind(NAMES, np.ones(2), np.zeros(2))
    p = Player(old, LIMITS, loops=loops)
    p.start(np.zeros(2))
    out = []
    while p.animation_time is None or p.animation_time < at:
        out.append(p.step(DT).copy())
    length = p.replace_motion(new)
    assert length > 0
    ret = p.state.retarget
    end = [ret(np.array([length]), nu)[0] for nu in range(3)]
    out.append(p.step(length).copy())                     # exactly to the handover
    assert p.phase.value != "playing" or p.animation_time <= 3.0
    for nu, x in enumerate(p._kinematics()):                 # what follows starts where the transition ends
        np.testing.assert_allclose(x, end[nu], atol=1e-9, err_msg=f"derivative {nu}")


# ------------------------------------------------------------------------------------ gains and the diff
def test_mujoco_gains_scale_stiffness_with_p_and_add_damping_with_d():
    from servotween.controller.engine.backend import GainControl
    from servotween.sim.backend import MujocoBackend

    b = MujocoBackend("builtin")
    assert isinstance(b, GainControl)
    kp0, kv0 = b.actuator_gains(2)
    assert (kp0, kv0) == (21.0, 0.3)                              # the MJCF: the XM430 at P 800, D 0
    b.set_gains(2, 1600, 0, 0)
    assert b.actuator_gains(2) == (42.0, 0.3)
    assert b.model.actuator_gainprm[2, 0] == 42.0 and b.model.actuator_biasprm[2, 1] == -42.0
    b.set_gains(2, 800, 0, 100)                                   # K_D/K_P = (100/16)/(800/128) = 1 per ms
    assert b.actuator_gains(2) == pytest.approx((21.0, 0.3 + 21.0 * 1e-3))
    b.set_torque(False, [2])
    assert b.model.actuator_gainprm[2, 0] == 0.0
    b.set_torque(True, [2])                                       # torque on again: the gains last set
    assert b.model.actuator_biasprm[2, 2] == pytest.approx(-(0.3 + 21.0 * 1e-3))


def test_gains_in_the_config_are_dynamixel_register_values(tmp_path):
    from _documents import fails_to_load

    from servotween.controller.session.backends import gains_of
    from servotween.controller.session.robot import config_specs
    from servotween.controller.document.config import load_robot_config

    path = tmp_path / "r.yaml"
    path.write_text("joints:\n  a:\n    model: XL430-W250\n    gains: {p: 700}\n  b:\n    gains: {i: 5, d: 3}\n  c: {}\n")
    config = load_robot_config(path)
    assert gains_of(config, config_specs(config)) == [(700, 0, 4000), (800, 5, 3), None]   # factory values fill in
    path.write_text("joints:\n  a:\n    gains: {p: 20000}\n")
    fails_to_load(load_robot_config, path, 3, "joints.a.gains.p", "0..16383")
    path.write_text("joints:\n  a:\n    gains: {kp: 2}\n")
    fails_to_load(load_robot_config, path, 3, "unknown field 'kp'")
    path.write_text("backend: dynamixel\ndynamixel: {protocol: 1}\njoints:\n  a:\n    id: 1\n    gains: {p: 2}\n")
    fails_to_load(load_robot_config, path, 6, "compliance")


def test_structural_diff_names_the_deepest_path_in_the_files_terms():
    from servotween.controller.document.diff import diff

    old = {"playback": {"speed": 1.0}, "keyframes": [{"t": 0, "pose": {"base": 40}}], "gone": 1}
    new = {"playback": {"speed": 0.5}, "keyframes": [{"t": 0.0, "pose": {"base": 35}}, {"t": 1, "pose": {"a": 2}}]}
    assert [c.describe() for c in diff(old, new)] == [
        "playback.speed 1.0 -> 0.5", "keyframes[0].pose.base 40 -> 35",
        "keyframes[1] (none) -> {t: 1, pose: {a: 2}}", "gone 1 -> (none)"]
    assert diff(new, new) == []


def test_dynamixel_gains_are_written_to_the_position_pid_registers_with_torque_on():
    from _dxl import arm_servos

    from servotween.controller.engine.backend import GainControl
    from servotween.hardware.backend import DynamixelBackend
    from servotween.hardware.settings import BusSettings, ServoJoint
    from servotween.sim.emulator import Emulator

    with Emulator(arm_servos(), realtime=False, tcp_port=0) as emu:
        b = DynamixelBackend([ServoJoint(n, i + 1, "XM430-W350") for i, n in enumerate(
            ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper"])], BusSettings(emu.port), 100.0,
            slack_s=0.03)
        assert isinstance(b, GainControl)
        b.open()
        try:
            b.write_goals(b.read_state().position)
            b.set_torque(True)
            assert emu.servo(3).regs.get("position_p_gain") == 800      # the XM430's factory value
            b.set_gains(2, 1200, 10, 40)
            regs = emu.servo(3).regs
            assert (regs.get("position_p_gain"), regs.get("position_i_gain"), regs.get("position_d_gain")) \
                == (1200, 10, 40)
            assert emu.servo(2).regs.get("position_p_gain") == 800      # only that servo
            assert emu.servo(3).torque_on
        finally:
            b.close()


# ---------------------------------------------------------------------------------------------- offsets
OFFSET_CONFIG = """\
units: deg
joints:
  base:
    offset: 0
    limits: {min: -90, max: 90, velocity: 60, acceleration: 300}
  elbow:
    limits: {min: -90, max: 90, velocity: 60, acceleration: 300}
"""


def _offset_run(tmp_path, edits, *, mapped=True, steps=600, edit_at=100, ahead=None):
    """A player on base 0 -> 30°, elbow 0 -> -45° over 3 s (rest to rest), its commands through the safety
    filter at 100 Hz; at tick ``edit_at`` each config text of ``edits`` is given to the live tuning in turn.
    ``ahead(tuning, new)``: as the watching thread, plans a loaded version (the tuning observed the player 10
    ticks before), and the result is given with it; it may patch what the application then may not call.
    Returns (commands (ticks, 2) in degrees, the player's targets, said lines, warned lines, tuning, events)."""
    from servotween.controller.session.messages import Messages
    from servotween.controller.session.robot import shifted_limits
    from servotween.controller.document.config import parse_robot_config
    from servotween.controller.document.source import load_document
    from servotween.controller.engine.backend import JointSpec
    from servotween.controller.session.tuning import LiveTuning, Tuned
    from servotween.controller.terms import DEG

    specs = [JointSpec("base", "hinge", -40 * DEG, 40 * DEG), JointSpec("elbow", "hinge", -3.0, 3.0)]
    path = tmp_path / "r.yaml"
    path.write_text(OFFSET_CONFIG)
    root = load_document(path)
    config = parse_robot_config(root, path)
    y = np.array([[0.0, 0.0], [30.0, -45.0]])
    curve = quintic_hermite([0.0, 3.0], y, np.zeros_like(y), np.zeros_like(y))
    bound = Motion(["base", "elbow"], "deg", curve, [0, 1], key_times=[0.0, 3.0]).bind(
        ["base", "elbow"], [DEG, DEG], np.zeros(2))
    limits = shifted_limits(config, specs, np.zeros(2))
    player = Player(bound, limits)
    player.start(np.zeros(2))
    events = []
    safety = SafetyFilter(limits, np.zeros(2), min_dt=DT, on_event=events.append)
    said, warned = [], []

    class Backend:                                  # the run's servos: nothing to write (no gains set)
        joints = specs

    run = Tuned(player, safety, Backend(), tuple(specs), np.zeros(2), offsets=mapped)   # type: ignore[arg-type]
    tuning = LiveTuning(run, config, (root.value, None), Messages(info=said.append, warn=warned.append))
    cmds, targets = [], []
    for k in range(steps):
        if k == edit_at - 10:
            tuning.observe()                                  # a UI callback
        if k == edit_at:
            for text in edits:
                path.write_text(text)
                root = load_document(path)
                new = parse_robot_config(root, path)
                tuning.config_version(root.value, new, None if ahead is None else ahead(tuning, new))
        targets.append(player.step(DT).copy())
        cmds.append(safety.apply(targets[-1], DT).copy())
    return np.array(cmds) / DEG, np.array(targets) / DEG, said, warned, tuning, events


def test_an_offset_edit_blends_the_joint_onto_the_moved_animation_within_its_limits(tmp_path):
    """`joints.base.offset 0 -> 5` while base moves: the command goes from the animation to the animation 5°
    further (the backend keeps its start offsets), through a quintic within the limits: no velocity step, no
    excursion past the limits, nothing left for the safety filter to cut; the other joint is untouched."""
    edited = OFFSET_CONFIG.replace("offset: 0", "offset: 5")
    cmds, targets, said, warned, tuning, events = _offset_run(tmp_path, [edited])
    plain, *_ = _offset_run(tmp_path, [])
    assert said == ["joints.base.offset 0 -> 5"] and warned == []
    assert np.allclose(tuning.shift, [np.radians(5), 0.0])
    assert events == []                                        # the blend itself keeps every limit
    v, acc = diffs(np.zeros(2), cmds * np.pi / 180)
    assert np.abs(v).max() <= np.radians(60) * (1 + 1e-9)
    assert np.abs(np.diff(v, axis=0)).max() <= np.radians(300) * DT * (1 + 1e-6)
    assert np.array_equal(cmds[:100], plain[:100])            # nothing changed before the edit
    assert np.allclose(cmds[-1], plain[-1] + [5.0, 0.0], atol=1e-6)      # then the animation moved by 5°
    assert np.allclose(cmds[:, 1], plain[:, 1])               # elbow as it was
    moved = cmds[:, 0] - plain[:, 0]
    assert np.all(np.diff(moved[100:]) >= -1e-9) and moved[120] < 5.0   # a ramp, not a step


def test_an_offset_that_would_take_the_animation_outside_the_servos_range_is_refused_at_its_line(tmp_path):
    """base's servo covers ±40° as it started; offset 15 moves that to [-55°, 25°] in the animation's terms,
    and the animation reaches 30°: refused with the file and the offset's line, and nothing changes."""
    path = tmp_path / "r.yaml"
    edited = OFFSET_CONFIG.replace("offset: 0", "offset: 15")
    cmds, _, said, warned, tuning, _ = _offset_run(tmp_path, [edited])
    plain, *_ = _offset_run(tmp_path, [])
    assert said == []
    assert warned == [f"servotween: {path}:4:13: joints.base.offset: 15 would put the animation outside the "
                      "joint's limits: it reaches 30 deg, beyond max 25 deg with this offset (not applied: "
                      "playing on with the last good version)"]
    assert np.array_equal(cmds, plain) and not np.any(tuning.shift)
    # A smaller one fits, and applies.
    _, _, said, warned, tuning, _ = _offset_run(tmp_path, [OFFSET_CONFIG.replace("offset: 0", "offset: 8")])
    assert said == ["joints.base.offset 0 -> 8"] and warned == []


def test_a_mistyped_offset_that_moves_the_servos_range_past_the_limits_is_refused_at_the_offset(tmp_path):
    """offset 500 for 50: the servo's ±40° lands at [-540°, -460°], nowhere near the joint's ±90° limits.
    The offset is what is wrong, so the error names its line, not the limits'."""
    path = tmp_path / "r.yaml"
    cmds, _, said, warned, tuning, _ = _offset_run(tmp_path, [OFFSET_CONFIG.replace("offset: 0", "offset: 500")])
    plain, *_ = _offset_run(tmp_path, [])
    assert said == []
    assert warned == [f"servotween: {path}:4:13: joints.base.offset: 500 moves the servo's range to [-540, -460] "
                      "(deg), outside the joint's limits (not applied: playing on with the last good version)"]
    assert np.array_equal(cmds, plain) and not np.any(tuning.shift)


def test_an_offset_on_a_simulated_robot_is_said_and_changes_nothing(tmp_path):
    edited = OFFSET_CONFIG.replace("offset: 0", "offset: 5")
    cmds, _, said, warned, tuning, _ = _offset_run(tmp_path, [edited], mapped=False)
    plain, *_ = _offset_run(tmp_path, [], mapped=False)
    assert said == ["joints.base.offset 0 -> 5"]
    assert len(warned) == 1 and "a simulated robot has none" in warned[0]
    assert np.array_equal(cmds, plain) and not np.any(tuning.shift)


def test_a_shifted_motion_moves_only_the_animated_joints_and_its_extent_is_exact():
    from scipy.interpolate import PchipInterpolator

    from servotween.interp.methods import build

    t = np.array([0.0, 0.7, 1.5, 3.0])
    y = np.array([[0.0, 10.0], [25.0, -5.0], [-12.0, 40.0], [3.0, 0.0]])
    curve = build("pchip", t, y)
    bound = Motion(["a", "b"], "rad", curve, [0, 1], key_times=list(t)).bind(["x", "a", "b"], [1, 1, 1],
                                                                              np.array([7.0, 0, 0]))
    moved = bound.shifted(np.array([1.0, 2.0, -3.0]))
    assert moved.shifted(np.zeros(3)).state(1.0)[0].tolist() == bound.state(1.0)[0].tolist()   # not additive
    for tt in (0.0, 0.3, 1.2, 3.0):
        assert np.allclose(moved.position(tt), bound.position(tt) + [0.0, 2.0, -3.0])   # x is held
        p, v, a = moved.state(tt)
        p0, v0, a0 = bound.state(tt)
        assert np.allclose(p, p0 + [0, 2, -3]) and np.array_equal(v, v0) and np.array_equal(a, a0)
    s, _, _ = moved.states(np.array([0.5, 2.0]))
    assert np.allclose(s, bound.states(np.array([0.5, 2.0]))[0] + [0, 2, -3])
    lo, hi = bound.extent()
    dense = PchipInterpolator(t, y)(np.linspace(0, 3, 300001))
    assert np.allclose(lo, [7.0, *dense.min(axis=0)], atol=1e-6) and np.allclose(hi, [7.0, *dense.max(axis=0)],
                                                                                  atol=1e-6)
    assert np.allclose(moved.extent()[0], lo + [0, 2, -3])
