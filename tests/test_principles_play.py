"""The principles from the file to the robot: `play` sends what `check` checked (simulated arm and the Dynamixel
emulator), and a modifier never makes them disagree (hypothesis: random exaggerate, overlap and follow_through
on a small animation — if check passes, play's commands stay within the limits and the safety filter never
steps in; if it fails, play refuses)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from servotween.controller.document.bundled import bundled_path
from servotween.controller.cli.main import main
from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.sim.emulator import Emulator

from _dxl import arm_servos, dxl_config
from _telemetry import read_telemetry

ARM = Path(bundled_path("robots/arm.yaml"))
LIMITS = {name: j["limits"] for name, j in yaml.safe_load(ARM.read_text())["joints"].items()}
WAVE = Path(bundled_path("animations/wave_principles.yaml"))
SMALL = """\
interpolation: pchip
keyframes:
  - t: 0
    pose: {{shoulder: 0, elbow: 0}}
    ease: out
  - t: 0.8
    pose: {{shoulder: 25, elbow: -30}}
    ease: in_out
  - t: 1.6
    pose: {{shoulder: 0, elbow: 0}}
    ease: in
modifiers:
  - exaggerate: {{factor: {factor}}}
  - overlap: {delay}
  - follow_through: {{frequency: {frequency}, damping: {damping}}}
    joints: [elbow]
"""
"""A small animation with a modifier of each kind, its parameters to fill in."""


def within_limits(header: list[str], rows: np.ndarray, joints) -> None:
    """The commands (telemetry, 4 decimals) stay within each joint's position, velocity and acceleration limits."""
    dt = np.diff(rows[:, 0])
    for joint in joints:
        lim = LIMITS[joint]
        cmd = rows[:, header.index(f"{joint}.cmd")]
        assert lim["min"] - 1e-6 <= cmd.min() and cmd.max() <= lim["max"] + 1e-6, joint
        v = np.diff(cmd) / dt
        assert np.abs(v).max() <= lim["velocity"] * (1 + 1e-6) + 1e-4 / dt.min(), joint
        a = np.diff(v) / dt[1:]
        assert np.abs(a).max() <= lim["acceleration"] * (1 + 1e-6) + 2e-4 / dt.min() ** 2, joint


def test_play_sends_the_principled_motion_check_passed(tmp_path, capsys):
    out = tmp_path / "t.csv"
    assert main(["check", str(WAVE), "--robot", "arm"]) == 0
    assert main(["play", str(WAVE), "--fast", "--telemetry", str(out), "--no-lead"]) == 0
    err = capsys.readouterr().err
    assert "warning" not in err, err
    header, rows, _ = read_telemetry(out)
    motion = compile_animation(load_animation(WAVE))
    lo, hi = motion.tracks.extrema().min, motion.tracks.extrema().max
    for c, col in enumerate(motion.track_columns):
        joint = motion.joints[col]
        target = rows[:, header.index(f"{joint}.target")]
        cmd = rows[:, header.index(f"{joint}.cmd")]
        assert target.min() >= lo[c] - 1e-4 and target.max() <= hi[c] + 1e-4, joint
        assert target.max() - target.min() > 0.9 * (hi[c] - lo[c]), joint    # the whole motion, sampled
        assert np.abs(cmd - target).max() < 1e-6, joint                       # nothing for the filter to do
    within_limits(header, rows, LIMITS)
    # The wrist's follow-through settles after its last key (4.85 s with the overlap), as compiled.
    assert motion.span[1] > 5.4
    pitch = rows[:, header.index("wrist_pitch.target")]
    assert abs(pitch[-1] - motion.sample(motion.span[1])[motion.joints.index("wrist_pitch")]) < 1e-4


def test_a_principled_animation_plays_on_the_emulated_dynamixel_servos(tmp_path, capsys):
    """Real time on the emulated bus: a short one (exaggerate, overlap, follow_through) rather than the wave."""
    anim, out = tmp_path / "a.yaml", tmp_path / "t.csv"
    anim.write_text(SMALL.format(factor=1.2, delay=0.05, frequency=2.0, damping=0.5))
    assert main(["check", str(anim), "--robot", "arm"]) == 0
    with Emulator(arm_servos()) as emu:
        robot = dxl_config(tmp_path, emu.port, latency_ms=10, no_reply_ms=2000)
        code = main(["play", str(anim), "--robot", str(robot), "--telemetry", str(out), "--no-lead"])
    err = capsys.readouterr().err
    assert code == 0, err
    header, rows, _ = read_telemetry(out)
    motion = compile_animation(load_animation(anim))
    e = motion.tracks.extrema()
    for c, col in enumerate(motion.track_columns):
        joint = motion.joints[col]
        target = rows[:, header.index(f"{joint}.target")]
        assert abs(target.max() - e.max[c]) < 0.5 and abs(target.min() - e.min[c]) < 0.5, joint
        cmd = rows[:, header.index(f"{joint}.cmd")]
        assert np.abs(cmd - target).max() < 1e-6, joint                     # feasible: sent as it is
        meas = rows[:, header.index(f"{joint}.meas")]
        assert np.ptp(meas) > 0.8 * np.ptp(target) and abs(meas[-1] - target[-1]) < 0.5, joint  # followed it




@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(factor=st.floats(0.5, 3.0), delay=st.floats(0.02, 0.4), frequency=st.floats(0.5, 6.0),
       damping=st.floats(0.1, 2.0))
@example(factor=0.6, delay=0.05, frequency=1.0, damping=1.0)           # passes check, plays
@example(factor=3.0, delay=0.4, frequency=6.0, damping=0.1)            # fails check, refused
def test_a_modifier_never_makes_check_disagree_with_what_play_sends(tmp_path_factory, capsys, factor, delay,
                                                                    frequency, damping):
    tmp = tmp_path_factory.mktemp("p")
    anim = tmp / "a.yaml"
    anim.write_text(SMALL.format(factor=round(factor, 3), delay=round(delay, 3), frequency=round(frequency, 3),
                                 damping=round(damping, 3)))
    checked = main(["check", str(anim), "--robot", "arm"])
    capsys.readouterr()
    out = tmp / "t.csv"
    played = main(["play", str(anim), "--fast", "--telemetry", str(out), "--no-lead"])
    err = capsys.readouterr().err
    if checked == 1:
        assert played == 1 and not out.exists()                         # refused before anything moved
        return
    assert checked == 0 and played == 0, err
    assert "warning" not in err, err                                   # the safety filter never stepped in
    header, rows, _ = read_telemetry(out)
    within_limits(header, rows, ["shoulder", "elbow"])
    for joint in ("shoulder", "elbow"):
        assert np.abs(rows[:, header.index(f"{joint}.cmd")] - rows[:, header.index(f"{joint}.target")]).max() < 1e-6

