"""The lag compensation and `identify` at the gains in force: on the simulated arm the `auto` lead models each
servo at the config's P/I/D (its integral term too), follows gains tuned while playing, and `identify` measures
at the gains `play` runs with. Lock-step simulation throughout."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from servotween.controller.document.bundled import bundled_path
from servotween.controller.cli.main import main
from servotween.controller.engine.lead import Lead, Response
from servotween.controller.engine.limits import JointLimits

from _telemetry import read_telemetry

ARM = Path(bundled_path("robots/arm.yaml")).read_text()
DEMO = str(bundled_path("animations/demo.yaml"))
JOINTS = ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper")
SERVO = "    model: XM430-W350\n"


def arm_with(tmp_path: Path, gains: str | None, name: str = "arm.yaml") -> Path:
    """The bundled arm's config with ``gains`` (a flow mapping) on every joint, or as it is (None)."""
    assert ARM.count(SERVO) == len(JOINTS)
    path = tmp_path / name
    path.write_text(ARM if gains is None else ARM.replace(SERVO, SERVO + f"    gains: {gains}\n"))
    return path


def demo_errors(tmp_path: Path, robot: Path, *flags: str) -> tuple[np.ndarray, list[str], np.ndarray]:
    """`play demo --fast --telemetry`: per joint the largest |target − meas| (deg), the header and the rows."""
    out = tmp_path / f"{robot.stem}{''.join(flags)}.csv"
    assert main(["play", DEMO, "--robot", str(robot), "--fast", "--telemetry", str(out), *flags]) == 0
    header, rows, _ = read_telemetry(out)
    error = [np.abs(rows[:, header.index(f"{j}.target")] - rows[:, header.index(f"{j}.meas")]).max()
             for j in JOINTS]
    return np.array(error), header, rows


@pytest.mark.parametrize("gains, unled_worst", [("{p: 1600}", 3.0), ("{i: 1000}", 3.9)])
def test_the_auto_lead_tracks_the_demo_at_the_gains_the_config_sets(tmp_path, gains, unled_worst):
    """Modelled at the factory gains, the demo tracked up to 3.1° off (P 1600) and 4.2° (I 1000); at the gains
    in force every joint stays within 0.5° of its target, as at the factory gains (0.44°), and what is sent
    stays within the velocity limits."""
    robot = arm_with(tmp_path, gains)
    error, header, rows = demo_errors(tmp_path, robot)
    assert error.max() < 0.5, dict(zip(JOINTS, error))
    unled, _, _ = demo_errors(tmp_path, robot, "--no-lead")
    assert unled.max() > unled_worst                       # the lead has work to do at these gains
    velocity_limits = [180, 120, 150, 200, 240, 180]
    for joint, limit in zip(JOINTS, velocity_limits):
        cmd = rows[:, header.index(f"{joint}.cmd")]
        assert np.abs(np.diff(cmd)).max() / 0.01 <= limit * (1 + 1e-9)
    # The run ends with the command at rest on the last target (with I, once the integral's share is let go).
    for joint in JOINTS:
        assert rows[-1, header.index(f"{joint}.cmd")] == rows[-1, header.index(f"{joint}.target")]


def test_factory_gains_written_explicitly_play_the_same_telemetry_as_none(tmp_path):
    """`gains: {p: 800, i: 0, d: 0}` are the XM430's factory gains the model stands for: the same file, byte
    for byte, as a config without gains."""
    plain, explicit = tmp_path / "plain.csv", tmp_path / "explicit.csv"
    assert main(["play", DEMO, "--robot", str(arm_with(tmp_path, None)), "--fast", "--telemetry",
                 str(plain)]) == 0
    assert main(["play", DEMO, "--robot", str(arm_with(tmp_path, "{p: 800, i: 0, d: 0}", "f.yaml")), "--fast",
                 "--telemetry", str(explicit)]) == 0
    assert explicit.read_bytes() == plain.read_bytes()


def _lead_on_the_arm(tmp_path, gains: str | None):
    from servotween.controller.session.backends import Connection, apply_gains, make_robot, make_twin
    from servotween.controller.session.robot import joint_limits, make_lead
    from servotween.controller.document.config import load_robot_config

    config = load_robot_config(arm_with(tmp_path, gains))
    twin = make_twin(config)
    robot = make_robot(config, Connection(fast=True, rate_hz=100))
    backend = robot.backend
    backend.open()
    specs = list(backend.joints)
    assert apply_gains(config, backend, pytest.fail) is not None
    lead, _ = make_lead(config, specs, joint_limits(config, specs), 100.0, "sim", twin, robot.servos)
    return lead, backend


def test_a_live_gain_change_remodels_the_auto_lead_as_a_fresh_start_would(tmp_path):
    """The shoulder's P 800 -> 1600 and I 0 -> 1000 written while playing: the lead's responses become those
    a run started at these gains has (lag halved, an integral rate of ki/kp)."""
    lead, backend = _lead_on_the_arm(tmp_path, None)
    started = lead.responses
    before = started[1]
    backend.set_gains(1, 1600, 1000, 0)
    assert lead.remodel()
    fresh, _ = _lead_on_the_arm(tmp_path, "{p: 1600, i: 1000}")
    assert lead.responses[1] == fresh.responses[1]
    assert lead.responses[1].time == pytest.approx(before.time / 2, rel=0.02)
    assert lead.responses[1].integral == pytest.approx(1.953125 * 1000 / 1600)    # ki/kp = 1.953 I / P
    assert lead.responses[0] == started[0] and lead.responses[2:] == started[2:]    # the others as they were


def _ramp_lead(responses, n_ticks, change_at=None, new=None, changes=None):
    """A lead on a ramp at 0.5 rad/s: its commands and how far each leads its target. ``changes``: tick ->
    the responses set then (``change_at``/``new``: one of them)."""
    limits = JointLimits(np.array([-10.0]), np.array([10.0]), np.array([5.0]), np.array([50.0]))
    lead = Lead(responses, 0.01, limits)
    lead.reset(np.zeros(1))
    changes = dict(changes or {})
    if change_at is not None:
        changes[change_at] = new
    cmds, ahead = [], []
    for k in range(n_ticks):
        if k in changes:
            lead.set_responses(changes[k])
        cmds.append(lead.step(np.array([0.5 * 0.01 * max(0, k - lead.horizon)]), 0.01)[0])
        ahead.append(cmds[-1] - lead.target[0])
    return np.array(cmds), np.array(ahead)


def test_new_responses_blend_in_without_a_step_and_then_lead_as_their_own():
    """On a ramp at 0.5 rad/s a lag of 57 ms -> 28 ms: the command moves between the two leads over the blend
    (0.5 s) with no step larger than the ramp's own per tick plus the blend's share, then leads by 28 ms."""
    old, new = Response(0.057, 0.0022), Response(0.028, 0.0011)
    cmds, ahead = _ramp_lead([old], 300, change_at=150, new=[new])
    steps = np.diff(cmds)
    ramp = 0.5 * 0.01
    blend_share = 0.5 * (0.057 - 0.028) / 50                     # the lead's change spread over 50 ticks
    assert steps.max() <= ramp + blend_share + 1e-12 and steps[150:].min() >= ramp - blend_share - 1e-12
    _, fresh = _ramp_lead([new], 300)
    assert ahead[-50:] == pytest.approx(fresh[-50:], abs=1e-12)   # once blended, ahead as the new lead is
    assert ahead[-1] == pytest.approx(0.5 * (0.028 + 0.005), abs=1e-9)  # lag + half a tick, at 0.5 rad/s


def test_a_change_during_a_blend_continues_from_the_mix_without_a_step():
    """57 ms -> 28 ms, then back to 57 ms 0.1 s later (a fifth into the first blend): the second blend starts
    from the mix in force, so no tick's change of the command departs from the ramp's more than a single
    blend's does; once blended, the command leads as the last responses do."""
    old, new = Response(0.057, 0.0022), Response(0.028, 0.0011)
    ramp = 0.5 * 0.01
    single, _ = _ramp_lead([old], 300, change_at=150, new=[new])
    twice, ahead = _ramp_lead([old], 300, changes={150: [new], 160: [old]})
    worst_single = np.abs(np.diff(single)[140:] - ramp).max()
    assert worst_single == pytest.approx(0.5 * (0.057 - 0.028) / 50, rel=0.01)   # the lead's change / 50 ticks
    assert np.abs(np.diff(twice)[140:] - ramp).max() <= worst_single + 1e-12
    _, fresh = _ramp_lead([old], 300)
    assert ahead[-50:] == pytest.approx(fresh[-50:], abs=1e-12)


def test_identify_measures_at_the_configs_gains_and_says_which(tmp_path, capsys):
    """`identify` writes the config's gains as `play` does before the move: P 1600 halves the measured lag
    (28 ms against 57 ms at the factory gains), and the output names the gains."""
    leads = {}
    for gains in (None, "{p: 1600}"):
        assert main(["identify", "--robot", str(arm_with(tmp_path, gains)), "--fast"]) == 0
        out = capsys.readouterr().out
        first = out.splitlines()[0]
        assert (("at the servos' own gains" in first) if gains is None
                else ("at gains P 1600 I 0 D 0 on every joint" in first)), first
        leads[gains] = yaml.safe_load(out[out.index("joints:"):])["joints"]
    for joint in JOINTS:
        factory, stiff = leads[None][joint]["lead"]["time"], leads["{p: 1600}"][joint]["lead"]["time"]
        assert stiff == pytest.approx(factory / 2, rel=0.05), joint


def test_gains_tuned_while_playing_the_demo_are_followed_by_the_lead(tmp_path):
    """`play demo --fast --loop 0` at the factory gains; `gains: {p: 1600}` saved on every joint while it plays.
    Left at the factory model the lead would trail by up to 2.6°; it follows the new gains, so after the blend
    every joint stays within 0.5° of its target, as before the edit."""
    import signal
    import subprocess
    import sys
    import time

    from test_live_play import Lines

    robot, out = arm_with(tmp_path, None), tmp_path / "t.csv"
    proc = subprocess.Popen([sys.executable, "-m", "servotween.controller.cli", "play", DEMO, "--robot",
                             str(robot), "--fast", "--loop", "0", "--telemetry", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def last_time():
        lines = out.read_text().splitlines() if out.exists() else []
        return float(lines[-1].split(",")[0]) if len(lines) > 1 else -1.0

    def until(condition, timeout=60.0):
        end = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < end and proc.poll() is None, proc.stderr.read() if proc.poll() else ""
            time.sleep(0.02)

    try:
        until(lambda: last_time() >= 3.0)
        before = last_time()
        robot.write_text(ARM.replace(SERVO, SERVO + "    gains: {p: 1600}\n"))
        Lines(proc.stdout).wait_for("joints.gripper.gains (none) -> {p: 1600}", timeout=30)
        applied_by = last_time() + 1.0                        # rows are in the file at most 1 s after
        until(lambda: last_time() >= applied_by + 16.0)       # two loops of the demo at the new gains
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 130, proc.stderr.read()
    assert "lag compensation" not in proc.stderr.read()       # it followed: no note about it
    header, rows, _ = read_telemetry(out)
    t = rows[:, 0]
    for joint in JOINTS:
        error = np.abs(rows[:, header.index(f"{joint}.target")] - rows[:, header.index(f"{joint}.meas")])
        assert error[t <= before].max() < 0.5, joint
        after = error[(t > applied_by + 1.0) & (t <= applied_by + 16.0)]
        assert after.size > 1000 and after.max() < 0.5, (joint, after.max())


def test_a_lead_that_cannot_follow_new_gains_is_said_once(tmp_path):
    """A lead of fixed responses (a joint's `lead:`, a hardware robot's) and gains edited twice while playing:
    one note that the lag compensation keeps its responses; the gains are written both times."""
    from servotween.controller.session.messages import Messages
    from servotween.controller.session.robot import shifted_limits
    from servotween.controller.document.config import parse_robot_config
    from servotween.controller.document.source import load_document
    from servotween.controller.engine.backend import JointSpec
    from servotween.controller.engine.player import Player
    from servotween.controller.engine.safety import SafetyFilter
    from servotween.controller.session.tuning import LiveTuning, Tuned
    from servotween.controller.document.motion import Motion
    from servotween.controller.terms import DEG
    from servotween.interp import quintic_hermite

    text = "units: deg\njoints:\n  base:\n    lead: 0.05\n    limits: {min: -90, max: 90, velocity: 60}\n"
    specs = [JointSpec("base", "hinge", -3.0, 3.0)]
    path = tmp_path / "r.yaml"
    path.write_text(text)
    root = load_document(path)
    config = parse_robot_config(root, path)
    limits = shifted_limits(config, specs, np.zeros(1))
    y = np.array([[0.0], [30.0]])
    bound = Motion(["base"], "deg", quintic_hermite([0.0, 3.0], y, np.zeros_like(y), np.zeros_like(y)), [0],
                   key_times=[0.0, 3.0]).bind(["base"], [DEG], np.zeros(1))
    player = Player(bound, limits)
    written, warned = [], []

    class Backend:
        joints = specs

        def set_gains(self, joint, p, i, d):
            written.append((joint, p, i, d))

    lead = Lead([Response(0.05)], 0.01, limits)
    run = Tuned(player, SafetyFilter(limits, np.zeros(1)), Backend(), tuple(specs), np.zeros(1), lead)
    tuning = LiveTuning(run, config, (root.value, None), Messages(info=lambda line: None, warn=warned.append))
    for p in (1200, 1600):
        path.write_text(text + f"    gains: {{p: {p}}}\n")
        root = load_document(path)
        tuning.config_version(root.value, parse_robot_config(root, path))
    assert written == [(0, 1200, 0, 0), (0, 1600, 0, 0)]
    assert len(warned) == 1 and "lag compensation keeps the responses it started with" in warned[0]
    assert lead.responses == (Response(0.05),)
