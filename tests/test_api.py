"""The front door, ``import servotween as st``, used as docs/api.md tells a script to use it.

The guide's script is run as it is written; the other tests drive the bundled simulated arm (lock-step) and the
Dynamixel backend against the emulator through the API alone, and read what the robot did from the telemetry.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import servotween as st
from servotween.controller.document.bundled import bundled_path

from _dxl import ARM, arm_servos, dxl_config

ROOT = Path(__file__).resolve().parents[1]
ARM_TICK_S = 0.01
"""The bundled arm's control period (rate_hz 100)."""
LEAD_WINDOW_TICKS = 30
"""At most this many ticks from the player's setpoint to the telemetry's target (the lag compensation's
look-ahead, on the bundled arm)."""
WAVE = """\
name: wave
interpolation: cubic_spline
keyframes:
  - {t: 0.0, pose: {base: 0, shoulder: 0, elbow: 0}}
  - {t: 1.0, pose: {base: 40, shoulder: -20, elbow: 45}}
  - {t: 2.0, pose: {base: -40, shoulder: -20, elbow: 45}}
  - {t: 3.0, pose: {base: 0, shoulder: 0, elbow: 0}}
"""


@pytest.fixture
def wave(tmp_path):
    path = tmp_path / "wave.yaml"
    path.write_text(WAVE)
    return path


@pytest.fixture(scope="module")
def session():
    quiet = st.Messages(info=lambda line: None, warn=lambda line: None)
    with st.connect("arm", fast=True, messages=quiet) as s:
        yield s


def guide_script() -> str:
    text = (ROOT / "docs" / "api.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "docs/api.md has a python example"
    return blocks[0]


def test_the_guide_script_runs_as_written(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    proc = subprocess.run([sys.executable, "-c", guide_script()], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("ok on arm (3 joints, 3.000 s")
    assert lines[1] == "done"
    ticks, ended = re.fullmatch(r"(\d+) ticks, base ended at (-?[\d.]+)°", lines[2]).groups()
    assert int(ticks) > 3.0 / ARM_TICK_S and abs(float(ended)) < 1.0      # the wave ends at base 0
    assert lines[3] == "stopped"
    assert abs(float(lines[4]) - 30.0) < 1.0                           # move_to got there


def test_the_front_door_names_what_it_exports_and_loads_them_on_first_use():
    code = ("import sys, servotween as st; assert 'mujoco' not in sys.modules, 'mujoco on import'; "
            "names = [getattr(st, n) for n in st.__all__]; assert set(st.__all__) <= set(dir(st)); print(len(names))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert int(proc.stdout) == len(st.__all__)
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        st.nothing  # noqa: B018


def test_load_check_and_compile_without_a_robot(wave):
    anim = st.load_animation(wave)
    assert isinstance(anim, st.Animation) and anim.name == "wave"
    robot = st.load_robot("arm")
    assert isinstance(robot, st.RobotConfig) and robot.name == "arm"
    assert st.check(anim, robot).ok and st.check(str(wave), "arm").ok     # a path and a name do as well
    motion = st.compile(anim)
    assert motion.joints == ("base", "shoulder", "elbow") and motion.duration == 3.0
    t = np.array([0.0, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(motion.sample(t), [[0, 0, 0], [40, -20, 45], [-40, -20, 45], [0, 0, 0]], atol=1e-9)
    assert motion.sample(t, 1).shape == (4, 3)


def test_a_violation_is_reported_with_joint_kind_time_value_and_limit():
    report = st.check(bundled_path("animations/violation_demo.yaml"), "arm")
    assert not report.ok
    kinds = {(v.joint, v.kind) for v in report.violations}
    assert ("gripper", "velocity") in kinds and ("base", "acceleration") in kinds
    v = report.violations[0]
    assert isinstance(v, st.Violation) and abs(v.value) > abs(v.limit) > 0 and 0.0 <= v.time <= 4.0
    assert all(np.sign(v.value) == np.sign(v.limit) for v in report.violations)   # the bound on that side
    assert "limit violation" in report.summary() and report.lines()


@pytest.mark.parametrize("call, message", [
    (lambda: st.load_animation("missing.yaml"), "missing.yaml"),
    (lambda: st.load_robot("no-such-robot"), "no-such-robot"),
    (lambda: st.check(bundled_path("animations/demo.yaml"), "arm", loops=-1), "loops: expected a whole number"),
    (lambda: st.prepare(bundled_path("animations/demo.yaml"), "arm", feasibility="maybe"), "feasibility: expected one of"),
])
def test_a_mistake_is_a_one_line_user_error(call, message):
    with pytest.raises(st.UserError) as err:
        call()
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_bad_file_names_its_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(WAVE.replace("cubic_spline", "cubic"))
    with pytest.raises(st.UserError) as err:
        st.load_animation(path)
    assert err.value.line == 2 and str(err.value).startswith(f"{path}:2:")
    assert "unknown method 'cubic'" in str(err.value)


def test_play_returns_the_telemetry_as_arrays(session, wave):
    run = session.play(wave)
    assert isinstance(run, st.RunResult) and run.outcome == "done" and run.exit_code == 0
    tel = run.telemetry
    n = len(tel["time"])
    assert n > 3.0 / ARM_TICK_S
    for joint in session.joints:
        for column in ("target", "cmd", "meas"):
            assert isinstance(tel[f"{joint}.{column}"], np.ndarray) and len(tel[f"{joint}.{column}"]) == n
    np.testing.assert_allclose(np.diff(tel["time"]), ARM_TICK_S, atol=1e-9)
    curve = st.compile(wave).sample(np.linspace(0.0, 3.0, 3001))[:, 0]
    assert tel["base.target"].max() == pytest.approx(curve.max(), abs=0.01)     # the curve, in degrees
    assert abs(tel["base.meas"][-1]) < 1.0 and abs(tel["elbow.meas"][-1]) < 1.0


def test_play_refuses_what_exceeds_the_limits_before_anything_moves(session):
    before = session.state().position
    with pytest.raises(st.Infeasible) as refused:
        session.play(bundled_path("animations/violation_demo.yaml"))
    assert not refused.value.report.ok and "limit violation" in str(refused.value)
    np.testing.assert_allclose(session.state().position, before, atol=1e-3)


def _within_limits(session, tel, slack=1.02):
    """Every command within the position and velocity limits (config units; velocity by differences)."""
    to_deg = np.degrees(1.0)
    for i, joint in enumerate(session.joints):
        cmd = tel[f"{joint}.cmd"]
        assert cmd.min() >= session.limits.lower[i] * to_deg - 1e-6, joint
        assert cmd.max() <= session.limits.upper[i] * to_deg + 1e-6, joint
        assert np.abs(np.diff(cmd)).max() / ARM_TICK_S <= session.limits.velocity[i] * to_deg * slack, joint


def test_retime_plays_a_too_fast_animation_slower_within_the_limits(session, tmp_path):
    fast = tmp_path / "fast.yaml"
    fast.write_text(WAVE.replace("base: 40", "base: 160").replace("base: -40", "base: -160"))
    with pytest.raises(st.Infeasible):
        session.play(fast)
    run = session.play(fast, feasibility="retime")
    assert run.outcome == "done" and run.telemetry["time"][-1] > 3.2       # slowed where needed
    assert run.telemetry["base.target"].max() > 159.0                      # all the way, nonetheless
    _within_limits(session, run.telemetry)


def test_clamp_plays_steps_and_corners_through_the_safety_filter(session):
    run = session.play(bundled_path("animations/violation_demo.yaml"), feasibility="clamp")
    assert run.outcome == "done"
    _within_limits(session, run.telemetry)


def test_a_started_playback_pauses_seeks_resumes_and_stops_through_its_handle(session, wave):
    session.move_to({"base": 0, "shoulder": 0, "elbow": 0})
    steps: list[tuple[str, int]] = []

    def script(handle):                         # between ticks, in the playing thread: deterministic
        status = handle.status
        if not steps and status.phase == "playing" and status.time_in_animation >= 0.5:
            handle.pause()
            steps.append(("pause", status.ticks))
        elif len(steps) == 1 and status.phase == "paused" and status.speed == 0.0:
            steps.append(("halted", status.ticks))
        elif len(steps) == 2 and status.ticks > steps[1][1] + 50:
            handle.seek(2.0)
            steps.append(("seek", status.ticks))
        elif len(steps) == 3 and status.phase == "paused":          # the seek's move has ended
            steps.append(("there", status.ticks))
        elif len(steps) == 4 and status.ticks > steps[3][1] + 50:
            handle.resume()
            steps.append(("resume", status.ticks))
        elif len(steps) == 5 and status.ticks > steps[4][1] + 30:
            handle.stop()
            steps.append(("stop", status.ticks))

    handle = session.start(wave, loops=0, on_tick=script)
    assert isinstance(handle, st.Playback)
    with pytest.raises(RuntimeError, match="already running"):
        session.play(wave)
    run = handle.wait(timeout=120)
    assert [s for s, _ in steps] == ["pause", "halted", "seek", "there", "resume", "stop"]
    assert run.outcome == "stopped" and handle.done and handle.status.done
    target = run.telemetry["base.target"]
    paused, halted, sought, there, resumed = (tick for _, tick in steps[:5])
    assert halted - paused < 100                          # eased to a halt within a second
    delay = LEAD_WINDOW_TICKS                             # the target column is the lead's, that much later
    held = target[halted + delay:sought]                  # then held
    assert np.ptp(held) < 1e-6 and 20.0 < held[0] < 44.0
    at_seek = target[there + delay:resumed]               # at rest on the pose at t = 2.0 s, still paused
    np.testing.assert_allclose(at_seek, -40.0, atol=1e-6)
    assert resumed - sought < 300                         # the seek's move took less than 3 s
    _within_limits(session, run.telemetry)                # the seek moved within the limits
    assert abs(run.telemetry["base.cmd"][-1] - target[-1]) < 1e-6


def test_set_speed_slows_the_playback(session, wave):
    speeds = []

    def slow(handle):
        if handle.status.ticks >= 20 and handle.target_speed == 1.0:
            handle.set_speed(0.5)
        speeds.append(handle.status.speed)

    run = session.play(wave, on_tick=slow)
    normal = session.play(wave)
    assert run.outcome == "done" and speeds[-1] == pytest.approx(0.5)
    assert len(run.telemetry["time"]) > 1.5 * len(normal.telemetry["time"]) * 0.9


@pytest.mark.parametrize("call, message", [
    (lambda h: h.set_speed(0), "set_speed: expected a number > 0"),
    (lambda h: h.seek(99.0), "seek: expected an animation time within [0, 3] s"),
])
def test_a_bad_control_value_is_refused_by_the_call(session, wave, call, message):
    handle = session.start(wave)
    try:
        with pytest.raises(st.UserError, match=re.escape(message)):
            call(handle)
    finally:
        handle.stop()
        assert handle.wait(timeout=60).outcome in ("stopped", "done")


def test_move_to_goes_there_at_rest_and_refuses_a_bad_pose(session):
    run = session.move_to({"base": 30, "gripper": 20})
    assert run.outcome == "done"
    assert run.telemetry["base.target"][-1] == pytest.approx(30) and run.telemetry["gripper.target"][-1] == \
        pytest.approx(20)
    assert abs(run.telemetry["base.meas"][-1] - 30) < 1.0 and abs(run.telemetry["gripper.meas"][-1] - 20) < 1.0
    _within_limits(session, run.telemetry)
    for pose, message in (({"nose": 1}, "no joint 'nose'"), ({"base": 500}, "expected a number within its limits"),
                          ({"base": "30"}, "expected a number"), ({}, "an empty pose")):
        with pytest.raises(st.UserError, match=re.escape(message)):
            session.move_to(pose)


def test_telemetry_to_a_file_never_overwrites_one(session, wave, tmp_path):
    out = tmp_path / "run.csv"
    session.play(wave, telemetry=out)
    first = out.read_text()
    assert first.splitlines()[0].startswith("time,") and len(first.splitlines()) > 300
    with pytest.raises(st.UserError, match="exists"):
        session.play(wave, telemetry=out)
    assert out.read_text() == first


def test_messages_go_where_the_script_says(tmp_path, capsys):
    said: list[str] = []
    anim = tmp_path / "far.yaml"
    anim.write_text(WAVE.replace("base: 40", "base: 160"))        # fast enough to need retiming
    with st.connect("arm", fast=True, messages=st.Messages(info=said.append, warn=said.append)) as s:
        s.play(anim, feasibility="retime")
    assert any("playing it retimed" in line for line in said)
    assert capsys.readouterr().err == ""


def test_a_session_on_dynamixel_servos_plays_through_the_sdk(tmp_path, wave):
    from servotween.sim.emulator import Emulator

    with Emulator(arm_servos()) as emu:
        robot = dxl_config(tmp_path, emu.port, latency_ms=10)
        said: list[str] = []
        with st.connect(robot, messages=st.Messages(info=said.append, warn=said.append)) as s:
            assert s.joints == ARM
            run = s.play(wave)
        assert run.outcome == "done", said
        assert abs(run.telemetry["elbow.cmd"][-1]) < 1e-6
        assert abs(emu.servo(3).regs.get("present_position") - 2048) < 30     # the servo itself went back to 0


def test_a_servo_that_does_not_answer_is_a_backend_error(tmp_path):
    from servotween.sim.emulator import Emulator

    with Emulator(arm_servos()[:5]) as emu:                   # no gripper on the bus
        robot = dxl_config(tmp_path, emu.port, latency_ms=10, no_reply_ms=100)
        with pytest.raises(st.BackendError, match="gripper"):
            st.connect(robot, messages=st.Messages(info=lambda line: None, warn=lambda line: None))
