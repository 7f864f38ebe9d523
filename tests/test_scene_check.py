"""`check` and `play` of one arm in a scene: two arms on a table with a cube (tests/data/two_arm_scene.xml).

Public two-arm MJCF scenes are not available offline; this scene, written here in their style (every geom
collides, a free object touches the robot, a second arm with a mimic constraint), stands in for them. The
torque the robot needs is its own chain's: a waist wave needs what it needs on the bare bundled arm, in its
upright start pose and with its fingers resting on the table (where the scene's contacts once counted
hundreds of N·m).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from servotween.controller.document.bundled import bundled_path
from servotween.controller.session.check import assess
from servotween.controller.cli.main import main
from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import load_robot_config
from servotween.controller.engine.feasibility import TorqueModel, torque_violations

from _telemetry import read_telemetry

DATA = Path(__file__).parent / "data"
WAVE = """name: waist_wave
keyframes:
  - {t: 0.0, pose: {base: 0}}
  - {t: 1.5, pose: {base: 45}, ease: in_out}
  - {t: 3.0, pose: {base: 0}}
"""
RESTING = {"shoulder": 60, "elbow": 60, "wrist_pitch": 18.64}     # the fingers rest on the table


def robot(tmp_path: Path, source: Path, model: str, initial: dict[str, float]) -> Path:
    """The robot config ``source`` with ``sim.model`` set to ``model`` (absolute) and ``sim.initial``."""
    config = yaml.safe_load(source.read_text())
    config["sim"] = {"model": model, "initial": initial}
    path = tmp_path / f"{source.stem}.yaml"
    path.write_text(yaml.safe_dump(config))
    return path


def peak_torque(anim: Path, config: Path) -> float:
    """The largest |torque| of the base along the motion, as check computes it (its samples, its twin)."""
    a = load_animation(anim)
    found = assess(a, compile_animation(a), load_robot_config(config))
    assert found.ok, found.lines()
    twin = found.twin
    assert twin is not None
    zero = TorqueModel(twin.start, twin.required_effort, np.zeros(len(found.names)))  # limit 0: each worst sample
    worst = torque_violations(found.motion, found.names, found.scale, zero)
    assert [v.joint for v in worst] == ["base"]
    return abs(worst[0].value)


@pytest.mark.parametrize("initial", [{}, RESTING], ids=["upright", "fingers on the table"])
def test_a_waist_wave_in_the_scene_passes_check_with_the_bare_arms_torque(tmp_path, capsys, initial):
    anim = tmp_path / "wave.yaml"
    anim.write_text(WAVE)
    scene = robot(tmp_path, DATA / "two_arm_scene.yaml", str(DATA / "two_arm_scene.xml"), initial)
    bare = robot(tmp_path, bundled_path("robots/arm.yaml"), "builtin", initial)
    assert main(["check", str(anim), "--robot", str(scene)]) == 0
    assert "ok on left_arm" in capsys.readouterr().out
    # Same chain (bodies, masses, joints), other bodies in other kinematic trees, contacts and constraints
    # left out: the two figures differ only by rounding (the cube alone once added 18 %).
    scene_peak, bare_peak = peak_torque(anim, scene), peak_torque(anim, bare)
    assert 0.1 < bare_peak < 4.1
    assert scene_peak == pytest.approx(bare_peak, rel=1e-9)


@pytest.mark.parametrize("initial", [{}, RESTING], ids=["upright", "fingers on the table"])
def test_play_fast_plays_the_wave_in_the_scene(tmp_path, capsys, initial):
    anim = tmp_path / "wave.yaml"
    anim.write_text(WAVE)
    scene = robot(tmp_path, DATA / "two_arm_scene.yaml", str(DATA / "two_arm_scene.xml"), initial)
    telemetry = tmp_path / "t.csv"
    assert main(["play", str(anim), "--robot", str(scene), "--fast", "--telemetry", str(telemetry)]) == 0
    assert "outcome: done" in capsys.readouterr().out
    header, rows, _ = read_telemetry(telemetry)
    target, meas = rows[:, header.index("base.target")], rows[:, header.index("base.meas")]
    assert target.max() == pytest.approx(45.0, abs=1e-6)
    assert np.max(np.abs(target - meas)) < 2.0             # the turntable turns (dragging the cube or fingers)
