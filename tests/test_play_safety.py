"""Safety end to end on the simulated arm, read off the telemetry a user gets: no command beyond a
position limit, no velocity or acceleration step beyond the configured limits — from a far start pose,
through an overshooting curve keyed at a limit, and across loop joins and speed changes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from servotween.controller.document.bundled import bundled_path
from servotween.controller.cli.main import main

from _telemetry import read_telemetry

ARM = Path(bundled_path("robots/arm.yaml"))
LIMITS = {name: j["limits"] for name, j in yaml.safe_load(ARM.read_text())["joints"].items()}
RATE = 100.0


def robot(tmp_path, **sim) -> Path:
    """A copy of the bundled arm config with extra `sim:` settings."""
    doc = yaml.safe_load(ARM.read_text())
    doc["sim"].update(sim)
    path = tmp_path / "arm.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def play(tmp_path, anim: Path, robot_path: Path, *extra: str) -> tuple[list[str], np.ndarray]:
    out = tmp_path / "t.csv"
    assert main(["play", str(anim), "--robot", str(robot_path), "--fast", "--telemetry", str(out),
                 *extra]) == 0
    header, rows, _ = read_telemetry(out)
    return header, rows


def assert_within_limits(header: list[str], rows: np.ndarray) -> None:
    dt = np.diff(rows[:, 0])
    for joint, lim in LIMITS.items():
        cmd = rows[:, header.index(f"{joint}.cmd")]
        tol = 1e-6
        assert cmd.min() >= lim["min"] - tol and cmd.max() <= lim["max"] + tol, joint
        v = np.diff(cmd) / dt
        assert np.max(np.abs(v)) <= lim["velocity"] * (1 + 1e-6) + tol, joint
        a = np.diff(v) / dt[1:]
        # telemetry has 4 decimals of a degree: second differences carry up to 2e-4 / dt² of rounding
        assert np.max(np.abs(a)) <= lim["acceleration"] * (1 + 1e-6) + 2e-4 / dt.min() ** 2, joint
    # the run ends at rest: the last command is held, so the last step must be a stop
    last = [rows[-1, header.index(f"{j}.cmd")] - rows[-2, header.index(f"{j}.cmd")] for j in LIMITS]
    assert np.allclose(last, 0.0, atol=1e-4)


def test_far_start_pose_blends_in_within_the_limits(tmp_path, capsys):
    far = robot(tmp_path, initial={"base": -150, "shoulder": 80, "elbow": 120, "gripper": 50})
    header, rows = play(tmp_path, Path(bundled_path("animations/demo.yaml")), far)
    assert_within_limits(header, rows)
    # no jump when torque comes on: the first command is within one tick's travel of where the arm was
    assert abs(rows[0, header.index("base.cmd")] + 150.0) <= LIMITS["base"]["velocity"] / RATE


def test_an_overshooting_curve_keyed_at_a_limit_is_clamped(tmp_path, capsys):
    anim = tmp_path / "overshoot.yaml"
    anim.write_text("""
interpolation: {method: cubic_spline, boundary: natural}
keyframes:
  - {t: 0, pose: {elbow: 0}}
  - {t: 1.0, pose: {elbow: 100}}
  - {t: 1.6, pose: {elbow: 130}}
  - {t: 2.2, pose: {elbow: 100}}
  - {t: 3.0, pose: {elbow: 0}}
""")
    header, rows = play(tmp_path, anim, ARM, "--clamp")      # play refuses it without: it leaves the limit
    assert_within_limits(header, rows)
    elbow = rows[:, header.index("elbow.target")]
    assert 129.0 < elbow.max() <= 130.0                         # it got there, and no further
    err = capsys.readouterr().err
    assert err.count("joint 'elbow': desired position") == 1    # reported once


def test_loops_and_speed_changes_stay_within_the_limits(tmp_path, capsys):
    anim = Path(bundled_path("animations/hermite.yaml"))     # ends away from where it starts
    header, rows = play(tmp_path, anim, ARM, "--loop", "3", "--speed", "1.6", "--clamp")  # a corner at 3.5 s
    assert_within_limits(header, rows)
    summary = capsys.readouterr().out
    assert "ticks" in summary
