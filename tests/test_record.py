"""`servotween record` (teach mode) on the simulated arm, its joints moved by a scripted hand; the keyframe
reduction checked with scipy's own interpolators; record -> file -> check -> play round trips."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.interpolate import CubicSpline, PchipInterpolator

from servotween.controller.cli import record
from servotween.controller.document.config import robot_config_path
from servotween.controller.cli.main import build_parser, main
from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.errors import UserError
from servotween.interp.reduce import fewest_keys

from _telemetry import read_telemetry

DEG = math.pi / 180


def hand_path(t: float) -> float:
    """Where the hand moves the elbow (deg): 0 at rest (where the arm starts), up to 45 and back to 25, at rest again by 3.2 s."""
    def smooth(u):
        u = min(max(u, 0.0), 1.0)
        return u * u * u * (10 - 15 * u + 6 * u * u)
    return 45 * smooth((t - 0.2) / 1.4) - 20 * smooth((t - 1.8) / 1.4)


class Hand:
    """Pushes a relaxed joint along ``hand_path`` with a stiff, damped spring (qfrc_applied), as a hand would."""

    def __init__(self, joint: str = "elbow", stiffness: float = 30.0, damping: float = 1.5,
                 strength: float = float("inf"), lead: float = 0.01):
        self.joint, self.k, self.d, self.strength, self.lead = joint, stiffness, damping, strength, lead
        self.log: list[tuple[float, float]] = []

    def __call__(self, backend, t: float) -> None:
        m, d = backend.model, backend.data
        j = m.joint(self.joint)
        q, v = d.qpos[j.qposadr[0]], d.qvel[j.dofadr[0]]
        goal = hand_path(t + self.lead) * DEG         # the force acts until the next push (a tick)
        force = self.k * (goal - q) - self.d * v
        d.qfrc_applied[j.dofadr[0]] = min(max(force, -self.strength), self.strength)
        self.log.append((t, q / DEG))


class Script:
    """Events at recording times: [(t, event), ...]."""

    def __init__(self, events):
        self.events = sorted(events)

    def poll(self, t):
        out = []
        while self.events and self.events[0][0] <= t:
            out.append(self.events.pop(0)[1])
        return out


def record_args(*argv):
    args = build_parser().parse_args(["record", *argv])
    args.robot = robot_config_path(args.robot) if args.robot else None
    return args


def test_enter_captures_keyframes_at_their_elapsed_times_and_the_others_hold(tmp_path, capsys):
    out = tmp_path / "taught.yaml"
    hand = Hand()
    script = Script([(0.2, "capture"), (1.6, "capture"), (3.3, "capture"), (3.4, "quit")])
    holds = []

    def tick(backend, t):
        hand(backend, t)
        holds.append(np.concatenate([backend.read_state().position, backend.data.ctrl[:6]]))

    assert record.run(record_args("-o", str(out), "--joints", "elbow", "--fast"), script, tick) == 0
    anim = load_animation(out)
    assert anim.joints == ("elbow",) and [k.t for k in anim.keyframes] == pytest.approx([0.0, 1.4, 3.1], abs=0.011)
    assert anim.robot.text == "arm"                                        # recorded on it: played on it
    elbow = [k.pose["elbow"] for k in anim.keyframes]
    assert elbow == pytest.approx([hand_path(0.2), hand_path(1.6), hand_path(3.3)], abs=1.5)
    holds = np.array(holds)
    others = [0, 1, 3, 4, 5]
    goals = holds[:, 6:]
    assert np.all(goals[:, others] == goals[0, others])                    # the others hold their goals,
    assert np.abs(holds[:, others] - holds[0, others]).max() < 3 * DEG     # sagging a little under the new load
    assert np.ptp(holds[:, 2]) > 30 * DEG
    np.testing.assert_array_equal(goals[:, 2], holds[:, 2])                # the relaxed goal follows the joint
    text = capsys.readouterr().out
    assert "keyframe 2 at 3.1" in text and f"wrote {out}: 3 keyframes" in text


def test_two_captures_at_one_time_make_one_keyframe(tmp_path, capsys):
    out = tmp_path / "twice.yaml"
    script = Script([(0.3, "capture"), (0.3, "capture"), (0.8, "capture"), (0.9, "quit")])
    assert record.run(record_args("-o", str(out), "--joints", "elbow", "--fast"), script, Hand()) == 0
    assert [k.t for k in load_animation(out).keyframes] == pytest.approx([0.0, 0.5], abs=0.011)
    said = capsys.readouterr().out
    assert "no keyframe: keyframe 0 was captured at this time already" in said and "wrote" in said


def test_spacing_sets_the_key_times(tmp_path, capsys):
    out = tmp_path / "spaced.yaml"
    script = Script([(0.3, "capture"), (0.5, "capture"), (2.0, "capture"), (2.1, "quit")])
    assert record.run(record_args("-o", str(out), "--joints", "elbow", "--spacing", "0.75", "--fast"),
                      script, Hand()) == 0
    assert [k.t for k in load_animation(out).keyframes] == [0.0, 0.75, 1.5]
    said = [line for line in capsys.readouterr().out.splitlines() if line.startswith("keyframe")]
    assert said == ["keyframe 0 at 0.0 s", "keyframe 1 at 0.75 s", "keyframe 2 at 1.5 s"]   # each key's t: as written


def test_continuous_recording_round_trip_check_and_play(tmp_path, capsys):
    """The stream becomes few keys whose curve is within the tolerance of every sample; the file passes check
    on the robot and plays back (lock-step) through the same poses."""
    out, telemetry = tmp_path / "stream.yaml", tmp_path / "t.csv"
    hand = Hand()
    script = Script([(3.6, "quit")])
    samples = []
    original = record.teach

    def teach(*a, **k):                         # keep the samples the file was reduced from
        rec = original(*a, **k)
        samples.append(rec)
        return rec

    record.teach = teach
    try:
        assert record.run(record_args("-o", str(out), "--joints", "elbow", "--continuous", "50", "--tolerance",
                                      "0.5", "--fast"), script, hand) == 0
    finally:
        record.teach = original
    rec = samples[0]
    assert rec.times.size >= 170                              # 50 Hz for 3.6 s
    anim = load_animation(out)
    n = len(anim.keyframes)
    assert 3 <= n <= 20, n                                    # a few keys for a smooth two-stroke move
    motion = compile_animation(anim)
    t = rec.times - rec.times[0]
    played = motion.sample(t)[:, 0]
    assert np.abs(played - rec.poses[:, 0] / DEG).max() <= 0.5 + 1e-9
    assert f"wrote {out}: {n} keyframes from {rec.times.size} samples within 0.5 deg" in capsys.readouterr().out
    # It passes check on the robot, and plays back through the recorded poses.
    assert main(["check", str(out), "--robot", "arm"]) == 0
    assert main(["play", str(out), "--fast", "--telemetry", str(telemetry)]) == 0
    header, rows, _ = read_telemetry(telemetry)
    target = rows[:, header.index("elbow.target")]
    recorded = rec.poses[:, 0] / DEG
    assert target.max() == pytest.approx(recorded.max(), abs=0.5)
    assert target.min() == pytest.approx(recorded.min(), abs=0.5)
    assert target[-1] == pytest.approx(recorded[-1], abs=0.5)


def test_nothing_is_written_over_an_existing_file_or_after_ctrl_c(tmp_path, capsys):
    out = tmp_path / "x.yaml"
    out.write_text("precious\n")
    assert main(["record", "-o", str(out), "--fast"]) == 2
    assert "--force" in capsys.readouterr().err and out.read_text() == "precious\n"
    out.unlink()
    flagged = Script([(0.5, "capture")])

    def interrupt(backend, t):
        if t > 1.0:
            import os
            import signal
            os.kill(os.getpid(), signal.SIGINT)

    assert record.run(record_args("-o", str(out), "--fast"), flagged, interrupt) == 130
    assert not out.exists()


def test_a_bus_failing_as_the_joints_are_powered_again_keeps_the_capture(tmp_path, capsys):
    from servotween.controller.errors import BackendError

    out = tmp_path / "kept.yaml"
    script = Script([(0.2, "capture"), (0.9, "capture"), (1.0, "quit")])
    hand = Hand()

    def tick(backend, t):
        hand(backend, t)
        if t >= 1.0:                              # the bus goes away as the recording ends

            def failing(enabled, joints=None):
                raise BackendError("joint 'elbow' (ID 3): [TxRxResult] There is no status packet!")
            backend.set_torque = failing

    assert record.run(record_args("-o", str(out), "--joints", "elbow", "--fast"), script, tick) == 3
    assert [k.t for k in load_animation(out).keyframes] == pytest.approx([0.0, 0.7], abs=0.011)
    captured = capsys.readouterr()
    assert f"wrote {out}: 2 keyframes" in captured.out
    (line,) = captured.err.strip().splitlines()
    assert line.startswith(f"servotween: {out} is written, but powering elbow again failed: joint 'elbow' (ID 3)")
    assert line.endswith("they may still be without torque")


@pytest.mark.parametrize("argv, message", [
    (["--joints", "elbo"], "no joint 'elbo' (did you mean 'elbow'?)"),
    (["--tolerance", "1"], "only with --continuous"),
    (["--method", "cubic_spine"], "did you mean 'cubic_spline'"),
    (["--continuous", "500"], "at most the control rate"),
])
def test_bad_arguments_are_one_line_errors(tmp_path, capsys, argv, message):
    assert main(["record", "-o", str(tmp_path / "r.yaml"), "--fast", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


# ------------------------------------------------------------------------------------------- the reduction
@pytest.mark.parametrize("method, scipy_curve", [
    ("pchip", PchipInterpolator),
    ("cubic_spline", lambda x, y: CubicSpline(x, y, bc_type="natural")),
])
def test_fewest_keys_reproduce_every_sample_within_the_tolerance_by_scipys_own_curve(method, scipy_curve):
    t = np.linspace(0.0, 6.0, 601)
    y = np.stack([30 * np.sin(t) + 5 * np.sin(3 * t), 10 * np.cos(2 * t) + 3 * t], axis=1)
    keep = fewest_keys(t, y, 0.2, method)
    assert keep[0] == 0 and keep[-1] == t.size - 1 and np.all(np.diff(keep) > 0)
    assert keep.size < 60                                      # of 601 samples
    err = np.abs(scipy_curve(t[keep], y[keep])(t) - y)
    assert err.max() <= 0.2 + 1e-9
    # Dropping any kept interior key breaks the tolerance somewhere (no key is redundant on its own).
    for k in keep[1:-1][:: max(1, keep.size // 8)]:
        fewer = keep[keep != k]
        assert np.abs(scipy_curve(t[fewer], y[fewer])(t) - y).max() > 0.2


def _stroke(t):
    """The hand's two-stroke move (deg) at the times ``t``."""
    return np.array([hand_path(x) for x in np.atleast_1d(t)])


def test_fewest_keys_within_acceleration_and_velocity_bounds_keep_more_samples_where_the_curve_needs_them():
    """PCHIP through the fewest keys of a smooth move reaches about three times the move's own acceleration
    (its slopes are chords, its acceleration jumps at the keys); with a bound, keys are added where the curve
    exceeds it, until scipy's PCHIP through them stays within it, still within the tolerance."""
    t = np.arange(0.0, 3.6, 0.04)
    y = _stroke(t)
    fine = np.linspace(0.0, t[-1], 20001)
    true_acc = np.abs(np.gradient(np.gradient(_stroke(fine), fine), fine)).max()    # about 133 deg/s²
    plain = fewest_keys(t, y, 1.0)
    assert np.abs(PchipInterpolator(t[plain], y[plain]).derivative(2)(fine)).max() > 2 * true_acc
    bound = 1.5 * true_acc
    keep = fewest_keys(t, y, 1.0, acceleration=bound, velocity=200.0)
    curve = PchipInterpolator(t[keep], y[keep])
    assert np.abs(curve.derivative(2)(fine)).max() <= bound * (1 + 1e-9)
    assert np.abs(curve(t) - y).max() <= 1.0 + 1e-9
    assert plain.size < keep.size < t.size // 2
    # A bound no curve through the samples can keep is met as far as the samples allow: no failure.
    assert fewest_keys(t, y, 1.0, acceleration=1.0).size <= t.size
    with pytest.raises(ValueError):
        fewest_keys(t, y, 1.0, velocity=0.0)


def test_fewest_keys_do_not_bend_the_curve_through_samples_whose_time_is_uncertain():
    """Readings that were taken some time after their stamps (a bus whose reply came late: the reading lies in
    [t, t + late]): bent through them, scipy's PCHIP swings at several times the move's acceleration; with
    ``late`` it passes within the tolerance of every sample inside its window, and stays smooth."""
    rng = np.random.default_rng(3)
    stamps = np.arange(0.0, 3.6, 0.04)
    late = np.where(rng.random(stamps.size) < 0.25, 0.02, 0.004)          # a quarter of the reads 20 ms late
    taken = stamps + late * rng.random(stamps.size)                        # when each position was read
    y = _stroke(taken)
    fine = np.linspace(0.0, stamps[-1], 20001)
    true_acc = np.abs(np.gradient(np.gradient(_stroke(fine), fine), fine)).max()
    bent = fewest_keys(stamps, y, 0.5)
    keep = fewest_keys(stamps, y, 0.5, late=late)
    assert np.abs(PchipInterpolator(stamps[bent], y[bent]).derivative(2)(fine)).max() > 5 * true_acc
    curve = PchipInterpolator(stamps[keep], y[keep])
    assert np.abs(curve.derivative(2)(fine)).max() < 4 * true_acc
    window = stamps[:, None] + late[:, None] * np.linspace(0, 1, 41)[None, :]
    nearest = np.abs(curve(window) - y[:, None]).min(axis=1)
    assert nearest.max() <= 0.5 + 1e-9
    with pytest.raises(ValueError):
        fewest_keys(stamps, y, 0.5, late=-late)


class _LateBus:
    """A backend whose reads sample a known move when their request goes out, or later, and whose reply may
    come late (a stalled machine, an emulator that got the processor late): each read advances the clock."""

    def __init__(self, clock, lateness):
        from servotween.controller.engine.backend import JointSpec

        self._clock, self.lateness = clock, lateness
        self.origin = clock.now()                          # the move's time 0
        self.joints = (JointSpec("elbow"),)
        self.reads = 0
        self.stamps: list[float] = []

    @property
    def clock(self):
        return self._clock

    def read_state(self):
        from servotween.controller.engine.backend import RobotState

        stamp = self._clock.now()
        taken, reply = self.lateness(self.reads)           # seconds after the request: read, and replied
        self.reads += 1
        self.stamps.append(stamp)
        self._clock.t += reply
        return RobotState(stamp, np.array([hand_path(stamp - self.origin + taken) * DEG]))

    def write_goals(self, goals):
        pass

    def set_torque(self, enabled, joints=None):
        pass


def test_a_stream_keeps_its_readings_times_and_keys_no_reading_whose_time_is_uncertain():
    """Samples take the backend's time of the reading (not when the reply came back, which a stall delays) and
    how long it took; the file's curve passes every sample while its reading was under way, keys none whose
    uncertain time would bend it, and keeps the robot's limits, where the old stamping (the time after the
    reply) put a burst of acceleration into it."""
    from _fakes import FakeClock

    draw = np.random.default_rng(7).random(1000)

    def lateness(k):                               # seconds after the request: position taken, reply read
        if k and draw[k] < 0.15:
            return 0.001, 0.045                    # the machine stalled before the reply was read
        if k and draw[k] < 0.3:
            return 0.02, 0.024                     # a reading taken late (an emulator that got the CPU late)
        return 0.0005, 0.004
    clock = FakeClock(start=10.0)
    bus = _LateBus(clock, lateness)
    from servotween.controller.session.backends import Robot
    from servotween.controller.session.teach import Sampling, keyframes, teach

    rec = teach(Robot(bus, "dynamixel"), [0], 50.0, Script([(3.6, "quit")]), sampling=Sampling(continuous_hz=25.0))
    t0 = bus.stamps[0] + lateness(0)[1] - bus.origin   # teach's start (move time): after the first reply
    stamps = np.array(bus.stamps[1:]) - bus.origin     # every tick's request, move time
    took = np.array([lateness(k) for k in range(1, bus.reads)])
    at = np.searchsorted(np.round(stamps, 9), np.round(rec.times + t0, 9))
    assert np.allclose(stamps[at], rec.times + t0, atol=1e-9)   # each sample at its reading's request time
    assert np.allclose(rec.spans, took[at, 1], atol=1e-9)       # with how long the reading took
    assert rec.times.size >= 60 and (took[at, 1] > 0.02).sum() >= 5
    times, poses = keyframes(rec, np.array([1 / DEG]), tolerance=1.0,
                             limits=(np.array([150.0]), np.array([750.0])))
    curve = PchipInterpolator(times, poses[:, 0])
    fine = np.linspace(times[0], times[-1], 20001)
    assert np.abs(curve.derivative(2)(fine)).max() <= 0.95 * 750
    assert np.abs(curve(fine) - _stroke(fine + rec.times[0] + t0)).max() <= 1.5     # the move, within 1.5°
    window = (rec.times - rec.times[0])[:, None] + rec.spans[:, None] * np.linspace(0, 1, 41)[None, :]
    assert np.abs(curve(window) - rec.poses[:, :1] / DEG).min(axis=1).max() <= 1.0
    keyed = np.isin(np.round(times, 4), np.round(rec.times - rec.times[0], 4))
    assert keyed.all()
    speed = np.abs(curve.derivative(1)(times))
    slow = np.isin(np.round(times, 4), np.round((rec.times - rec.times[0])[rec.spans > 0.02], 4))
    assert not (slow & (speed > 5.0)).any()             # no key on a stalled reading while the joint moves
    # Stamped when the reply came back (what a stall shifts), the same 25 Hz readings put a jerk past the limit.
    every = np.arange(1, stamps.size, 2)
    y = _stroke(stamps[every] + took[every, 0])
    replied = stamps[every] + took[every, 1]
    old = fewest_keys(replied, y, 1.0)
    fine = np.linspace(replied[0], replied[-1], 20001)
    assert np.abs(PchipInterpolator(replied[old], y[old]).derivative(2)(fine)).max() > 750


def test_fewest_keys_of_a_line_are_its_ends():
    t = np.linspace(0, 2, 50)
    assert list(fewest_keys(t, 3 * t - 1, 1e-6, "linear")) == [0, 49]
    assert list(fewest_keys(t[:2], t[:2], 0.1)) == [0, 1]
    with pytest.raises(ValueError):
        fewest_keys(t, t, 0.0)


def test_the_mujoco_hand_moves_only_a_relaxed_joint():
    """The scripted hand is weak against a powered servo: the push in the tests shows compliance, not force."""
    from servotween.sim.backend import MujocoBackend

    b = MujocoBackend("builtin")
    b.write_goals(b.read_state().position)
    b.set_torque(True)
    j = b.model.joint("elbow")
    start = b.data.qpos[j.qposadr[0]]
    for _ in range(500):
        b.data.qfrc_applied[j.dofadr[0]] = 0.3
        mujoco.mj_step(b.model, b.data)
    powered = abs(b.data.qpos[j.qposadr[0]] - start)
    b.set_torque(False, [2])
    for _ in range(500):
        b.data.qfrc_applied[j.dofadr[0]] = 0.3
        mujoco.mj_step(b.model, b.data)
    relaxed = abs(b.data.qpos[j.qposadr[0]] - start)
    assert powered < 1.5 * DEG < 5 * DEG < relaxed


def _settle(emu, joint: int, goal: float, within: float = 3 * DEG, timeout: float = 10.0) -> float:
    """Where the emulator's joint ``joint`` is (deg) once it has come within ``within`` of ``goal`` (rad), or
    after ``timeout`` s: an emulator sharing a loaded machine may still be working through the last goals."""
    import time

    end = time.monotonic() + timeout
    while True:
        with emu.bus.lock:
            q = float(emu.physics.position()[joint])
        if abs(q - goal) <= within or time.monotonic() > end:
            return q / DEG
        time.sleep(0.05)


def test_record_on_dynamixel_servos_over_the_emulator(tmp_path):
    """The same teach mode through the Dynamixel backend: Torque Enable 0 on the recorded servo (the emulator's
    joint goes limp), positions read over the bus (readings that failed are not samples), the others holding,
    torque on again at the end; the file passes `check` on the robot and plays back on the servos as written
    (recorded in real time on a shared machine, where ticks and the emulator's replies run late)."""
    from servotween.sim.emulator import Emulator

    from _dxl import arm_servos, dxl_config

    out, telemetry = tmp_path / "taught.yaml", tmp_path / "t.csv"
    with Emulator(arm_servos()) as emu:
        robot = dxl_config(tmp_path, emu.port, latency_ms=10, no_reply_ms=2000)   # a busy machine: patient
        physics = emu.physics
        hand = Hand(stiffness=10.0, damping=1.0, strength=2.0, lead=0.002)
        start: list[float] = []                 # the hand starts with the recording, and pushes on the
        log = []                                # emulator's physics time, every firmware pass (as a hand
                                                # would, however late the recording's ticks run)

        def push(physics):
            if start:
                hand(physics, physics.time - start[0])

        def started(backend, t):
            if not start:
                start.append(physics.time - t)
            log.append(float(physics.position()[2]) / DEG)

        physics.push = push
        captures = []
        original = record.teach

        def teach(*a, **k):                                     # keep the samples the file was reduced from
            captures.append(original(*a, **k))
            return captures[-1]

        record.teach = teach
        script = Script([(3.4, "quit")])
        try:
            assert record.run(record_args("-o", str(out), "--robot", str(robot), "--joints", "elbow",
                                          "--continuous", "25", "--tolerance", "1.0"), script, started) == 0
        finally:
            record.teach = original
        with emu.bus.lock:                                        # the hand lets go
            physics.push = None
            physics.data.qfrc_applied[:] = 0.0
        emu.sync()
        torque = emu.servo(3).read(64, 1)                       # Torque Enable (X-series address 64)
        assert main(["check", str(out), "--robot", str(robot)]) == 0
        assert main(["play", str(out), "--robot", str(robot), "--no-lead", "--telemetry", str(telemetry)]) == 0
        settled = _settle(emu, 2, load_animation(out).keyframes[-1].pose["elbow"] * DEG)
    anim = load_animation(out)
    assert not Path(anim.robot.text).is_absolute() and anim.robot.path.resolve() == Path(robot).resolve()
    recorded = np.array(log)
    assert np.ptp(recorded) > 20                                 # the hand moved the limp elbow
    keys = np.array([k.pose["elbow"] for k in anim.keyframes])
    # What the bus read is what the hand did: within its range, and the stroke's extent (a late tick may
    # miss the very top).
    assert recorded.min() - 1.0 <= keys.min() and keys.max() <= recorded.max() + 1.0
    assert keys.max() - keys.min() > 0.7 * np.ptp(recorded)
    assert 2 <= len(anim.keyframes) <= 30
    assert torque == b"\x01"                                    # powered again at the end
    assert settled == pytest.approx(keys[-1], abs=3.0)           # and it plays back on the servos
    header, rows, _ = read_telemetry(telemetry)
    # Every sample is within the tolerance of the file's curve while its reading was under way, and it was
    # played.
    rec = captures[0]
    t = rec.times - rec.times[0]
    samples = rec.poses[:, 0] / DEG
    window = t[:, None] + rec.spans[:, None] * np.linspace(0.0, 1.0, 21)[None, :]
    curve = compile_animation(anim).sample(window.ravel())[:, 0].reshape(window.shape)
    assert np.abs(curve - samples[:, None]).min(axis=1).max() <= 1.0 + 1e-9
    target = rows[:, header.index("elbow.target")]          # (rows only where ticks ran: a loaded machine
    assert np.ptp(target) > 0.7 * np.ptp(samples)           # skips some, and the top may fall between them)


def test_limits_that_miss_the_servos_range_stop_a_continuous_recording_before_it_starts(tmp_path, capsys):
    """Continuous mode keeps its keys within the limits, so limits min/max that do not overlap the servo's
    range are an error before anything is recorded (no capture to lose); keyframe mode does not use them."""
    arm = Path(robot_config_path("arm")).read_text()
    elbow = "    limits: {min: -130, max: 130, velocity: 150, acceleration: 750}\n"
    assert arm.count(elbow) == 1
    robot = tmp_path / "arm.yaml"
    robot.write_text(arm.replace(elbow, "    limits: {min: 400, max: 410, velocity: 150, acceleration: 750}\n"))
    out = tmp_path / "r.yaml"
    ticks = []
    args = record_args("-o", str(out), "--robot", str(robot), "--joints", "elbow", "--continuous", "50", "--fast")
    with pytest.raises(UserError, match="limits min/max do not overlap"):
        record.run(args, Script([(1.0, "quit")]), lambda backend, t: ticks.append(t))
    assert not ticks and not out.exists() and "recording" not in capsys.readouterr().out
    script = Script([(0.2, "capture"), (0.6, "capture"), (0.7, "quit")])
    assert record.run(record_args("-o", str(out), "--robot", str(robot), "--joints", "elbow", "--fast"),
                      script, Hand()) == 0
    assert len(load_animation(out).keyframes) == 2
