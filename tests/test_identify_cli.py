"""`servotween identify`: measures the simulated arm's responses, prints the YAML to add, and writes it only
with --write (after the diff); the YAML editing keeps everything else of the file."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from servotween.controller.document.bundled import bundled_path
from servotween.controller.document.edits.config import with_leads
from servotween.controller.cli.main import main
from servotween.controller.document.config import LeadSettings, load_robot_config
from servotween.controller.errors import UserError

from _telemetry import read_telemetry

ARM = Path(bundled_path("robots/arm.yaml"))
DEMO = str(bundled_path("animations/demo.yaml"))
JOINTS = ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper")


def arm_xml_servo():
    """kp, kv, joint damping and armature of the bundled arm's servo class, read from its MJCF."""
    import xml.etree.ElementTree as ET

    root = ET.parse(Path(__file__).resolve().parent.parent / "sim" / "models" / "arm.xml").getroot()
    servo = root.find("default/default[@class='servo']")
    position, joint = servo.find("position"), servo.find("joint")
    return (float(position.get("kp")), float(position.get("kv")), float(joint.get("damping")),
            float(joint.get("armature")))


@pytest.fixture
def arm(tmp_path):
    path = tmp_path / "arm.yaml"
    path.write_text(ARM.read_text())
    return path


def test_identify_prints_the_lead_of_every_joint_and_leaves_the_config_alone(arm, capsys):
    before = arm.read_bytes()
    assert main(["identify", "--robot", str(arm), "--fast"]) == 0
    assert arm.read_bytes() == before
    out = capsys.readouterr().out
    snippet = yaml.safe_load(out[out.index("joints:"):])
    kp, kv, damping, armature = arm_xml_servo()
    for joint in JOINTS:
        lead = snippet["joints"][joint]["lead"]
        assert lead["time"] == pytest.approx((kv + damping) / kp, rel=0.03)   # the servo's lag: 57 ms
        assert lead["acceleration"] >= armature / kp                        # rotor plus link inertia
    # Gravity loads the shoulder and elbow even upright: their compliance is 1/kp, in degrees per N·m.
    for joint in ("shoulder", "elbow"):
        assert snippet["joints"][joint]["lead"]["compliance"] == pytest.approx(180 / math.pi / kp, rel=0.05)
    assert "compliance" not in snippet["joints"]["base"]["lead"]              # a vertical axis: no gravity


def test_write_shows_the_diff_then_stores_it_and_play_uses_it(arm, capsys, tmp_path):
    assert main(["identify", "--robot", str(arm), "--fast", "--write"]) == 0
    out = capsys.readouterr().out
    assert f"--- {arm}" in out and "+    lead: {time: 0.05" in out and f"wrote {arm}" in out
    text = arm.read_text()
    assert text.count("lead:") == 6 and "# The bundled 6-joint desk arm" in text     # comments kept
    config = load_robot_config(arm)
    assert all(isinstance(config.joint(j).lead, LeadSettings) for j in JOINTS)
    # A second --write replaces the values instead of adding keys (a duplicate key would not load).
    arm.write_text(text.replace("lead: {time: 0.05", "lead: {time: 0.09", 1))
    assert main(["identify", "--robot", str(arm), "--fast", "--write"]) == 0
    assert "-    lead: {time: 0.09" in capsys.readouterr().out
    assert load_robot_config(arm).joint("base").lead.time < 0.06
    # Playing with the stored responses is on time as with the model's.
    telemetry = tmp_path / "t.csv"
    assert main(["play", DEMO, "--robot", str(arm), "--fast", "--telemetry", str(telemetry)]) == 0
    header, rows, _ = read_telemetry(telemetry)
    assert np.abs(rows[:, 2::3] - rows[:, 4::3]).max() <= 2.0


def test_identifying_from_python_gives_the_leads_in_the_configs_units_and_a_stop_measures_nothing(tmp_path):
    from servotween.controller.engine.runner import StopFlag
    from servotween.controller.session.identify import identifying

    robot = tmp_path / "arm.yaml"
    robot.write_text(ARM.read_text().replace("  shoulder:\n", "  shoulder:\n    gains: {p: 1600}\n", 1))
    with identifying(robot, fast=True) as probe:
        assert [g is not None for g in probe.gains] == [j == "shoulder" for j in JOINTS]   # written when connected
        found = probe.measure(5.0)
    assert [s.name for s in found.specs] == list(JOINTS) and list(found.unit_names) == ["deg"] * 6
    leads = found.leads()
    for joint, fit in zip(JOINTS, found.fits):
        assert leads[joint].time == fit.response.time
        assert leads[joint].compliance == pytest.approx(fit.response.compliance * 180 / math.pi, rel=1e-12)
    # P 1600 doubles the shoulder's stiffness of the factory P 800: its lag about halves.
    assert leads["shoulder"].time == pytest.approx(leads["elbow"].time / 2, rel=0.15)
    flag = StopFlag()
    flag.request()
    with identifying(robot, fast=True) as probe:
        stopped = probe.measure(5.0, stop=flag)
    assert stopped.fits is None and stopped.leads() == {} and stopped.stats.interrupted


LEAD = LeadSettings(0.0571, 0.00216, 2.73)


def test_with_leads_handles_flow_block_and_multi_line_entries(tmp_path):
    path = tmp_path / "robot.yaml"
    path.write_text("joints:\n"
                    "  a: {id: 1, limits: {min: -10}}   # flow\n"
                    "  b:\n"
                    "    id: 2\n"
                    "    lead:\n"
                    "      time: 0.2\n"
                    "\n"
                    "    # the limits\n"
                    "    limits: {max: 10}\n"
                    "  c:\n"
                    "    id: 3\n")
    new = with_leads(path, {"a": LEAD, "b": LEAD, "c": LEAD})
    assert new == ("joints:\n"
                   "  a: {lead: {time: 0.0571, acceleration: 0.00216, compliance: 2.73}, id: 1, limits: {min: -10}}"
                   "   # flow\n"
                   "  b:\n"
                   "    id: 2\n"
                   "    lead: {time: 0.0571, acceleration: 0.00216, compliance: 2.73}\n"
                   "\n"
                   "    # the limits\n"
                   "    limits: {max: 10}\n"
                   "  c:\n"
                   "    lead: {time: 0.0571, acceleration: 0.00216, compliance: 2.73}\n"
                   "    id: 3\n")


def test_with_leads_leaves_what_it_cannot_edit_to_the_user(tmp_path):
    flow = tmp_path / "flow.yaml"
    flow.write_text("joints:\n  a: {id: 1}\n  b: {id: 2, lead: 0.05}\n")
    with pytest.raises(UserError) as e:
        with_leads(flow, {"b": LEAD})
    assert e.value.line == 3 and "add `lead: {time: 0.0571" in e.value.message
    js = tmp_path / "robot.json"
    js.write_text('{"joints": {"a": {"id": 1}}}')
    with pytest.raises(UserError, match="YAML configs only"):
        with_leads(js, {"a": LEAD})
