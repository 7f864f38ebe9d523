"""`servotween bake` and `servotween check` through the CLI: output format, exit codes, one-line errors."""

from __future__ import annotations
from _cli import one_line, run

import csv
import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from servotween.controller.cli.bake import sample_times

ROOT = Path(__file__).parents[1]
ANIMATIONS = ROOT / "configs" / "animations"
ARM = ROOT / "configs" / "robots" / "arm.yaml"


def test_bake_header_units_and_inclusive_end(capsys, tmp_path):
    out_file = tmp_path / "pick.csv"
    code, out, err = run(capsys, "bake", ANIMATIONS / "pick.json", "--rate", 50, "-o", out_file)
    assert code == 0 and err == ""
    assert out == f"baked: {out_file} (201 rows)\n"                  # says where it wrote, as play does
    rows = list(csv.reader(out_file.open()))
    assert rows[0] == ["time", "base", "shoulder", "elbow", "gripper"]
    data = np.array(rows[1:], dtype=float)
    assert data[0, 0] == 0.0 and data[-1, 0] == 4.0 and len(data) == 201
    np.testing.assert_allclose(np.diff(data[:, 0]), 0.02, atol=1e-9)
    np.testing.assert_allclose(data[50, 1:], [0.5, 0.6, -0.9, 0.8], atol=1e-9)  # the key at 1.0 s, in rad


def test_bake_to_stdout_matches_the_motion(capsys):
    code, out, _ = run(capsys, "bake", ANIMATIONS / "demo.yaml", "--rate", 10)
    assert code == 0
    rows = list(csv.reader(io.StringIO(out)))
    assert rows[0][0] == "time" and len(rows) == 1 + 71
    assert [float(x) for x in rows[16][1:5]] == pytest.approx([40, 30, -60, 30], abs=1e-6)  # key at 1.5 s


def test_sample_times_end_on_the_last_key():
    t = sample_times((0.0, 1.0), 3.0)
    np.testing.assert_allclose(t, [0, 1 / 3, 2 / 3, 1.0])
    t = sample_times((0.5, 1.25), 2.0)     # 0.75 s is not a whole number of periods: the end is added
    np.testing.assert_allclose(t, [0.5, 1.0, 1.25])


def test_bake_writes_each_key_value_exactly_at_its_time(capsys, tmp_path):
    # The demo's last key sets every joint to 0 at 7 s: its row is all zeros, not rounding residue.
    code, out, _ = run(capsys, "bake", ANIMATIONS / "demo.yaml", "--rate", 10)
    assert code == 0
    assert out.splitlines()[-1] == "7,0,0,0,0,0,0"
    # A grid that starts at 0.1 s reaches 0.3 s as 0.1 + 2/10 = 0.30000000000000004; joint b's track ends
    # there while a's goes on, joint c is eased through 0 with catmull_rom.
    path = tmp_path / "keys.yaml"
    path.write_text("""interpolation: catmull_rom
keyframes:
  - {t: 0.1, pose: {a: 5, b: 3, c: -1}}
  - {t: 0.3, pose: {a: 0, b: 0, c: 0}, ease: in}
  - {t: 0.6, pose: {a: 2, c: 0.7}}
  - {t: 0.9, pose: {a: -1e-3, c: 0.1}}
""")
    code, out, _ = run(capsys, "bake", path, "--rate", 10)
    assert code == 0
    rows = {r[0]: r[1:] for r in csv.reader(io.StringIO(out))}
    assert rows["0.3"] == ["0", "0", "0"]
    assert rows["0.6"] == ["2", "0", "0.7"] and rows["0.9"] == ["-0.001", "0", "0.1"]


def test_sample_times_snap_to_key_times():
    t = sample_times((0.1, 0.9), 10.0, keys=[0.1, 0.3, 0.6, 0.9])
    assert 0.1 + 2 / 10 != 0.3 and t[2] == 0.3 and t[5] == 0.6 and t[-1] == 0.9
    np.testing.assert_allclose(t, 0.1 + np.arange(9) / 10, atol=1e-15)
    assert sample_times((0.0, 1.0), 4.0, keys=[0.2])[1] == 0.25   # a key between grid times adds nothing


def test_bake_never_overwrites_without_force(capsys, tmp_path):
    out_file = tmp_path / "x.csv"
    out_file.write_text("keep me")
    code, _, err = run(capsys, "bake", ANIMATIONS / "demo.yaml", "-o", out_file)
    assert code == 2
    one_line(err, str(out_file), "--force")
    assert out_file.read_text() == "keep me"
    code, _, _ = run(capsys, "bake", ANIMATIONS / "demo.yaml", "-o", out_file, "--force")
    assert code == 0 and out_file.read_text().startswith("time,")


@pytest.mark.parametrize("path", sorted(ANIMATIONS.iterdir()), ids=lambda p: p.name)
def test_check_accepts_every_example(capsys, path):
    code, out, _ = run(capsys, "check", path, "--robot", "none")     # the file alone
    assert code == 0 and ": ok:" in out


def test_check_bad_file_is_one_line_with_file_and_line(capsys, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("keyframes:\n  - t: 0\n    pose: {a: 1}\n  - t: zero\n    pose: {a: 2}\n")
    code, _, err = run(capsys, "check", bad)
    assert code == 2
    one_line(err, f"{bad}:4:", "keyframes[1].t")


def test_check_on_robot_reports_violations_with_exit_1(capsys):
    code, out, _ = run(capsys, "check", ANIMATIONS / "violation_demo.yaml", "--robot", ARM)
    assert code == 1
    assert "joint 'gripper': position jumps by 45 deg at t = 1.000 s" in out


def test_check_on_robot_passes_a_feasible_animation(capsys):
    code, out, _ = run(capsys, "check", ANIMATIONS / "demo.yaml", "--robot", ARM)
    assert code == 0 and "ok on arm" in out


def test_check_finds_position_velocity_and_torque_limits(capsys, tmp_path):
    anim = tmp_path / "fast.yaml"
    anim.write_text("""
interpolation: {method: cubic_spline, boundary: natural}
keyframes:
  - {t: 0, pose: {shoulder: 0}}
  - {t: 0.3, pose: {shoulder: 100}}
  - {t: 0.6, pose: {shoulder: 0}}
""")
    code, out, _ = run(capsys, "check", anim, "--robot", ARM)
    assert code == 1
    assert "joint 'shoulder': position reaches" in out and "beyond max 95 deg" in out
    assert "joint 'shoulder': velocity reaches" in out
    assert "joint 'shoulder': torque reaches" in out


def test_check_joint_missing_from_robot_is_bad_input(capsys, tmp_path):
    anim = tmp_path / "tail.yaml"
    anim.write_text("keyframes:\n  - t: 0\n    pose: {tail: 1}\n")
    code, _, err = run(capsys, "check", anim, "--robot", ARM)
    assert code == 2
    one_line(err, f"{anim}:3:12:", "'tail'")   # the pose entry that first sets it


@pytest.mark.parametrize("rate", ["-5", "inf", "nan", "0"])
def test_bad_arguments_exit_2_without_traceback(capsys, rate):
    code, _, err = run(capsys, "bake", ANIMATIONS / "demo.yaml", "--rate", rate)
    assert code == 2
    one_line(err, "--rate", "expected a finite number > 0")


def test_console_script_runs_as_a_module(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "servotween.controller.cli", "check",
                           str(ANIMATIONS / "pchip.yaml")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("keys", ["  - {t: 2, pose: {shoulder: 10}}\n",
                                  "  - {t: 0, pose: {shoulder: 0}}\n  - {t: 0.0015, pose: {shoulder: 1}}\n"],
                         ids=["one key", "keys 1.5 ms apart"])
def test_check_on_robot_samples_a_single_key_and_keys_closer_than_the_grid(capsys, tmp_path, keys):
    anim = tmp_path / "short.yaml"
    anim.write_text("keyframes:\n" + keys)
    code, out, err = run(capsys, "check", anim, "--robot", ARM)
    assert "Traceback" not in err and "torque checked by inverse dynamics" in out
    if "0.0015" in keys:   # 1° in 1.5 ms: 667 °/s and far beyond the actuator's torque
        assert code == 1 and "velocity reaches 666.7 deg/s" in out and "torque reaches" in out
    else:
        assert code == 0 and "ok on arm (1 joint, 0.000 s, 1 keyframe, 0 rotation channels;" in out


def _hardware_config(tmp_path, twin: bool) -> Path:
    """The bundled arm's config as a Dynamixel robot, with or without its MJCF twin."""
    text = ARM.read_text().replace("backend: sim", "backend: dynamixel")
    if not twin:
        text = text.replace("sim:\n  model: builtin", "sim:\n  initial: {}")
    path = tmp_path / "dxl.yaml"
    path.write_text(text)
    return path


FAST_SHOULDER = """
interpolation: {method: cubic_spline, boundary: natural}
keyframes:
  - {t: 0, pose: {shoulder: 0}}
  - {t: 0.3, pose: {shoulder: 90}}
  - {t: 0.6, pose: {shoulder: 0}}
"""


def test_check_on_a_hardware_config_uses_its_twin_offline(capsys, tmp_path):
    # No port is opened: the config names /dev/ttyUSB0, which does not exist here.
    robot = _hardware_config(tmp_path, twin=True)
    code, out, _ = run(capsys, "check", ANIMATIONS / "demo.yaml", "--robot", robot)
    assert code == 0 and "ok on arm" in out and "torque checked by inverse dynamics of the MJCF twin" in out
    anim = tmp_path / "fast.yaml"
    anim.write_text(FAST_SHOULDER)
    code, out, _ = run(capsys, "check", anim, "--robot", robot)
    assert code == 1 and "joint 'shoulder': torque reaches" in out and "joint 'shoulder': velocity reaches" in out


def test_check_without_a_twin_checks_kinematics_and_says_torque_was_not(capsys, tmp_path):
    robot = _hardware_config(tmp_path, twin=False)
    anim = tmp_path / "fast.yaml"
    anim.write_text(FAST_SHOULDER)
    code, out, _ = run(capsys, "check", anim, "--robot", robot)
    assert code == 1 and "joint 'shoulder': velocity reaches" in out
    assert "torque reaches" not in out
    assert "torque not checked (the config names no MJCF twin in sim.model)" in out


def test_the_commands_read_their_animation_with_the_collector_paused(capsys, tmp_path, monkeypatch):
    """bake, check and preview read the animation with the cyclic garbage collector off, and leave it on."""
    import gc

    from servotween.controller.cli import bake, check, preview

    seen = []
    for module in (bake, check, preview):
        real = module.read_animation
        monkeypatch.setattr(module, "read_animation",
                            lambda *a, real=real: seen.append(gc.isenabled()) or real(*a))
    assert gc.isenabled()
    run(capsys, "bake", ANIMATIONS / "pick.json", "-o", tmp_path / "a.csv")
    run(capsys, "check", ANIMATIONS / "pick.json", "--robot", ARM)
    run(capsys, "preview", ANIMATIONS / "pick.json", "-o", tmp_path / "a.png")
    assert seen == [False] * 3 and gc.isenabled()


def test_collector_paused_restores_what_it_found():
    import gc

    from servotween.controller.cli.terminal import collector_paused, frozen_heap

    with collector_paused():
        assert not gc.isenabled()
        made = [[i] for i in range(1000)]
    assert gc.isenabled() and gc.get_freeze_count() == 0 and all(gc.is_tracked(m) for m in made)
    gc.disable()
    try:
        with collector_paused():
            assert not gc.isenabled()
        assert not gc.isenabled()
    finally:
        gc.enable()
    with frozen_heap():                       # objects frozen by the program stay frozen
        frozen = gc.get_freeze_count()
        with collector_paused():
            pass
        assert gc.get_freeze_count() == frozen > 0
    with pytest.raises(ValueError), collector_paused():
        raise ValueError
    assert gc.isenabled()
