"""The torque check computes the inverse dynamics on coarse samples first and on every sample only where an excess
could hide; what it reports must be what every sample gives.

The oracle here is the plain computation: the robot's inverse dynamics on every sample of the check's grid and
the worst value beyond each joint's limit. The friction bound the coarse pass relies on is checked against
MuJoCo with friction loss switched off.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from servotween.controller.document.animation import parse_animation_text
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import load_robot_config
from servotween.controller.engine import feasibility
from servotween.controller.engine.feasibility import COARSE, TorqueModel, Violation, sample_times, torque_violations
from servotween.controller.session.check import assess
from servotween.sim.twin import Twin

ROOT = Path(__file__).resolve().parents[1]
ANIMATIONS = ROOT / "configs" / "animations"
ARM = ROOT / "configs" / "robots" / "arm.yaml"

JOINTS = [(j, j) for j in ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper")]


def _report(text: str):
    anim = parse_animation_text(text, "anim.yaml")
    return assess(anim, compile_animation(anim), load_robot_config(ARM))


def _every_sample(report, limit: np.ndarray) -> tuple[list[Violation], np.ndarray]:
    """The violations from the inverse dynamics on every sample (and the effort there, (m, n))."""
    motion, names, twin = report.motion, report.names, report.twin
    t = sample_times(motion.span, avoid=motion.key_times)
    cols = [names.index(j) for j in motion.joints]
    q = np.tile(twin.start, (t.size, 1))
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    for nu, arr in ((0, q), (1, qd), (2, qdd)):
        arr[:, cols] = motion.sample(t, nu) * report.scale[cols]
    effort = twin.required_effort(q, qd, qdd)
    out = []
    for r in cols:
        e, lim = effort[:, r], limit[r]
        hi, lo = int(np.argmax(e)), int(np.argmin(e))
        over, under = e[hi] - lim, -lim - e[lo]
        if max(over, under) > 1e-12 * max(1.0, lim):
            k, side = (hi, lim) if over >= under else (lo, -lim)
            out.append(Violation(names[r], "torque", float(e[k]), float(side), float(t[k])))
    return out, effort


def _check(report, limit: np.ndarray) -> list[Violation]:
    twin = report.twin
    return torque_violations(report.motion, report.names, report.scale,
                             TorqueModel(twin.start, twin.required_effort, limit, twin.friction()))


SHORT_FAST = """
interpolation: pchip
keyframes:
  - {t: 0.0, pose: {shoulder: 0, elbow: 0}}
  - {t: 1.0, pose: {shoulder: 10, elbow: -5}}
  - {t: 1.04, pose: {shoulder: 14, elbow: -9}}
  - {t: 2.0, pose: {shoulder: 0, elbow: 0}}
"""


@pytest.mark.parametrize("name", ["demo.yaml", "pchip.yaml", "spline.yaml", "easing.yaml", "hermite.yaml",
                                  "wave_principles.yaml"])
@pytest.mark.parametrize("share", [0.3, 0.8, 0.98, 0.999, 1.0, 1.01])
def test_the_torque_check_reports_what_every_sample_gives(name, share):
    anim_text = (ANIMATIONS / name).read_text()
    report = _report(anim_text)
    _, effort = _every_sample(report, np.full(6, np.inf))
    limit = np.abs(effort).max(axis=0) * share            # a limit at or near each joint's peak, or far below it
    expected, _ = _every_sample(report, limit)
    assert _check(report, limit) == expected


def test_an_excess_between_the_coarse_samples_of_a_short_fast_segment_is_found():
    report = _report(SHORT_FAST)
    _, effort = _every_sample(report, np.full(6, np.inf))
    t = sample_times(report.motion.span, avoid=report.motion.key_times)
    shoulder = report.names.index("shoulder")
    e = np.abs(effort[:, shoulder])
    peak = int(np.argmax(e))
    coarse = np.append(np.arange(0, t.size, COARSE), t.size - 1)
    assert peak not in coarse and 1.0 < t[peak] < 1.04      # inside the short segment, between coarse samples
    limit = np.full(6, np.inf)
    limit[shoulder] = 0.5 * (e[coarse].max() + e[peak])    # beyond the limit only between coarse samples
    expected, _ = _every_sample(report, limit)
    assert [v.joint for v in expected] == ["shoulder"]
    assert _check(report, limit) == expected


def test_a_long_smooth_motion_within_its_limits_needs_few_samples(monkeypatch):
    keys = "\n".join(f"  - {{t: {2 * i}, pose: {{shoulder: {(-1) ** i * 20}, elbow: {(-1) ** (i // 2) * 30}}}}}"
                     for i in range(31))
    report = _report(f"interpolation: pchip\nkeyframes:\n{keys}\n")
    computed = []
    samples = feasibility.effort_samples

    def counted(*args):
        at, values = samples(*args)
        computed.append(at.size)
        return at, values

    monkeypatch.setattr(feasibility, "effort_samples", counted)
    assert _check(report, report.torque.limit) == []
    every = sample_times(report.motion.span, avoid=report.motion.key_times).size
    assert computed[0] < 0.25 * every


def test_without_a_friction_bound_every_sample_is_computed(monkeypatch):
    report = _report(SHORT_FAST)
    computed = []
    samples = feasibility.effort_samples

    def counted(*args):
        at, values = samples(*args)
        computed.append(at.size)
        return at, values

    monkeypatch.setattr(feasibility, "effort_samples", counted)
    twin = report.twin
    torque_violations(report.motion, report.names, report.scale, TorqueModel(twin.start, twin.required_effort,
                                                                             twin.effort_limits()))
    assert computed == [sample_times(report.motion.span, avoid=report.motion.key_times).size]


def test_friction_changes_the_required_effort_by_at_most_the_twins_friction_bound():
    twin = Twin("builtin:arm", JOINTS)
    rng = np.random.default_rng(3)
    q = rng.uniform(-1.0, 1.0, size=(400, 6))
    qd = rng.uniform(-0.01, 0.01, size=(400, 6)) * rng.choice([0.0, 1.0, 100.0], size=(400, 1))
    qdd = rng.uniform(-20.0, 20.0, size=(400, 6))
    with_friction = twin.required_effort(q, qd, qdd)
    twin.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS
    without = twin.required_effort(q, qd, qdd)
    bound = twin.friction()
    np.testing.assert_array_equal(bound, twin.model.dof_frictionloss[:6])
    assert np.all(np.abs(with_friction - without) <= bound * (1 + 1e-9))
    assert np.abs(with_friction - without).max() > 0.5 * bound.max()        # friction is there and that large


def test_a_tendon_with_friction_makes_the_friction_bound_unknown(tmp_path):
    model = tmp_path / "tendon.xml"
    model.write_text("""<mujoco>
  <worldbody><body><joint name="a" type="hinge" frictionloss="0.1"/><geom size="0.1" mass="1"/>
    <body pos="0 0 0.3"><joint name="b" type="hinge"/><geom size="0.1" mass="1"/></body></body></worldbody>
  <tendon><fixed name="t" frictionloss="0.2"><joint joint="a" coef="1"/><joint joint="b" coef="1"/></fixed></tendon>
  <actuator><position joint="a" kp="10"/><position joint="b" kp="10"/></actuator>
</mujoco>""")
    assert np.all(np.isinf(Twin(model, [("a", "a"), ("b", "b")]).friction()))
    model.write_text(model.read_text().replace(' frictionloss="0.2"', ""))
    np.testing.assert_array_equal(Twin(model, [("a", "a"), ("b", "b")]).friction(), [0.1, 0.0])
