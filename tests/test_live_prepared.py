"""Live edits planned off the control loop: the watching thread plans, applying between ticks plans nothing.

Lock-step, without threads or clocks: "the watching thread" is a call made between two steps, with the planning
functions made to fail afterwards, so a test fails if applying the edit or any tick after it plans.
"""

from __future__ import annotations

import numpy as np
import pytest

from servotween.controller.engine import player as player_module
from servotween.controller.errors import UserError
from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.player import PREPARE_AHEAD, Player, prepare_motion

from test_live_engine import DT, LIMITS, OFFSET_CONFIG, _offset_run, diffs, motion


@pytest.fixture
def no_planning(monkeypatch):
    """Call it to make every planning function the player uses fail from then on."""

    def forbid():
        def fail(*args, **kwargs):
            raise AssertionError("planned on the control loop")

        for name in ("plan_playback", "plan_retarget", "plan_transition"):
            monkeypatch.setattr(player_module, name, fail)

    return forbid


def test_a_prepared_edit_is_taken_at_its_point_without_planning_and_joins_without_a_step(no_planning):
    """Snapshot at tick 100, planned "in another thread", committed 10 ticks later: the commands are the old
    motion's, bit for bit, up to the point ahead; then a transition from its exact state onto the new motion,
    within 90 % of the limits, and the new motion to its end. No planning after the snapshot's plan."""
    old, new = motion(0.8), motion(0.4)
    p, plain = Player(old, LIMITS), Player(old, LIMITS)
    p.start(np.zeros(2))
    plain.start(np.zeros(2))
    out = [p.step(DT).copy() for _ in range(100)]
    ref = [plain.step(DT).copy() for _ in range(100)]
    snap = p.snapshot()
    prepared = prepare_motion(snap, new)
    assert prepared is not None and prepared.at == pytest.approx(snap.tau + PREPARE_AHEAD)
    for _ in range(10):
        out.append(p.step(DT).copy())
        ref.append(plain.step(DT).copy())
    no_planning()
    assert p.commit(prepared)
    for _ in range(300):
        out.append(p.step(DT).copy())
        ref.append(plain.step(DT).copy())
    out, ref = np.array(out), np.array(ref)
    at = 100 + round((prepared.at - snap.tau) / DT) - 1     # the tick that reaches the point (to rounding)
    assert np.array_equal(out[:at], ref[:at])
    np.testing.assert_allclose(out[at], ref[at], rtol=0, atol=1e-12)   # the transition starts from that state
    assert not np.allclose(out[-150], ref[-150])                          # the edit did take effect
    v, acc = diffs(np.zeros(2), out)
    assert np.all(np.abs(v) <= LIMITS.velocity * 0.9 + 1e-6)
    assert np.all(np.abs(acc[1:]) <= LIMITS.acceleration * 0.9 + 0.05)    # finite differences of a quintic
    assert p.done and p.motion is new
    np.testing.assert_allclose(out[-1], new.position(3.0))


def test_a_prepared_edit_the_player_has_passed_is_refused_and_changes_nothing():
    """Committed once the player is past its point (or on another motion): False, nothing scheduled."""
    old, new = motion(0.8), motion(0.4)
    p = Player(old, LIMITS)
    p.start(np.zeros(2))
    for _ in range(100):
        p.step(DT)
    prepared = prepare_motion(p.snapshot(), new)
    assert prepared is not None
    for _ in range(int(PREPARE_AHEAD / DT) + 2):
        p.step(DT)
    assert not p.commit(prepared)
    other = Player(motion(0.6), LIMITS)
    other.start(np.zeros(2))
    for _ in range(100):
        other.step(DT)
    assert not other.commit(prepared)                  # planned against another motion
    for _ in range(300):
        p.step(DT)
    assert p.motion is old


def test_no_plan_is_made_where_the_timeline_is_not_on_a_stretch_with_room_ahead():
    """During the blend-in, and closer than the point ahead to the stretch's end: None (applied in place)."""
    p = Player(motion(0.8), LIMITS)
    p.start(np.array([0.5, 0.5]))                              # a blend-in first
    assert p.snapshot().tau is None
    assert prepare_motion(p.snapshot(), motion(0.4)) is None
    while p.time_in_animation < 3.0 - PREPARE_AHEAD / 2:
        p.step(DT)
    assert prepare_motion(p.snapshot(), motion(0.4)) is None


def test_new_limits_before_a_committed_edit_is_reached_take_the_edit_in_place():
    """A committed edit then new limits: the edit is not lost, it is applied at once for the new limits."""
    old, new = motion(0.8), motion(0.4)
    p = Player(old, LIMITS)
    p.start(np.zeros(2))
    for _ in range(100):
        p.step(DT)
    assert p.commit(prepare_motion(p.snapshot(), new))
    slower = JointLimits.build([-3.0, -3.0], [3.0, 3.0], [1.5, 1.5], [6.0, 6.0])
    p.set_limits(slower)
    assert p.motion is new and p.limits is slower
    out = np.array([p.step(DT).copy() for _ in range(300)])
    assert p.done
    np.testing.assert_allclose(out[-1], new.position(3.0))


def test_a_prepared_offset_edit_gives_the_commands_of_the_same_edit_planned_in_place_once_both_are_over(
        tmp_path, no_planning):
    """The tuning's own path: the watching thread's prepare_config, then config_version between ticks plans
    nothing; it says the same line, and once the blend is over the commands are the in-place run's (the
    animation moved by 5°), with no step on the way and nothing for the safety filter to cut."""
    edited = OFFSET_CONFIG.replace("offset: 0", "offset: 5")

    def ahead(tuning, new):
        planned = tuning.prepare_config(new)
        assert planned is not None and planned.motion is not None
        no_planning()
        return planned

    in_place, _, said_in_place, *_ = _offset_run(tmp_path, [edited])
    cmds, _, said, warned, tuning, events = _offset_run(tmp_path, [edited], ahead=ahead)
    assert said == said_in_place == ["joints.base.offset 0 -> 5"] and warned == []
    assert tuning.prepared == 1 and tuning.applied == 1
    assert events == []
    v, _ = diffs(np.zeros(2), cmds * np.pi / 180)
    assert np.abs(v).max() <= np.radians(60) * (1 + 1e-9)
    assert np.abs(np.diff(v, axis=0)).max() <= np.radians(300) * DT * (1 + 1e-6)
    np.testing.assert_allclose(cmds[-1], in_place[-1], atol=1e-6)
    assert np.array_equal(cmds[:100], in_place[:100])


def test_an_offset_edit_whose_plan_is_out_of_date_is_applied_in_place(tmp_path):
    """Planned against a config no longer in force (another version was applied meanwhile): in place, and
    the edit still takes effect."""
    edited = OFFSET_CONFIG.replace("offset: 0", "offset: 5")

    def stale(tuning, new):
        planned = tuning.prepare_config(new)
        tuning.config = tuning._effective(new)        # as if another version had been applied meanwhile
        return planned

    cmds, _, said, warned, tuning, _ = _offset_run(tmp_path, [edited], ahead=stale)
    in_place, *_ = _offset_run(tmp_path, [edited])
    assert tuning.prepared == 0 and tuning.applied == 1 and warned == []
    np.testing.assert_allclose(cmds, in_place, atol=1e-9)


def test_the_check_of_a_new_animation_while_playing_loads_no_model(tmp_path, monkeypatch):
    """A session hands live tuning the start check's MJCF twin: checking a new version in the watching thread
    (torque by inverse dynamics) compiles no model there (MuJoCo's compile would hold the interpreter, and the
    control loop with it)."""
    import servotween as st
    from servotween.controller.session import backends, check as check_module, session as session_module
    from servotween.controller.document.animation import load_animation
    from servotween.controller.document.compile import compile_animation

    anim = tmp_path / "a.yaml"
    anim.write_text("name: a\nkeyframes:\n  - t: 0\n    pose: {base: 0}\n  - t: 0.5\n    pose: {base: 5}\n")
    with st.connect("arm", fast=True) as session:
        plan = session.prepare(anim)
        assert plan.report.twin is not None

        def no_model(config):
            raise AssertionError("a model was loaded while playing")

        for module in (check_module, backends, session_module):     # wherever a twin could be made from
            monkeypatch.setattr(module, "make_twin", no_model, raising=False)
        check = session._live_check(plan)
        anim.write_text(anim.read_text().replace("base: 5", "base: 200"))     # beyond the base's limits
        new = load_animation(anim)
        with pytest.raises(UserError, match="base"):
            check(new, compile_animation(new), session.config)
        anim.write_text(anim.read_text().replace("base: 200", "base: 7"))
        new = load_animation(anim)
        assert check(new, motion := compile_animation(new), session.config) == (new, motion)


def test_the_watching_thread_leaves_the_process_settings_alone(tmp_path):
    """A loader runs with the interpreter's thread switch interval and garbage collector as the program set
    them, for a version that loads and for one that is rejected (library code changes no process setting)."""
    import gc
    import sys

    from servotween.controller.document.watch import DocumentWatch, Rejected, Version

    path = tmp_path / "a.yaml"
    path.write_text("a: 1\n")
    seen = []

    def loader(p):
        seen.append((sys.getswitchinterval(), gc.isenabled(), gc.get_threshold()))
        if "bad" in p.read_text():
            raise UserError("bad", str(p))
        return p.read_text()

    watch = DocumentWatch({"a": (path, loader)})
    before = (sys.getswitchinterval(), gc.isenabled(), gc.get_threshold())
    path.write_text("a: 2\n")
    watch.check("a")
    path.write_text("a: bad\n")
    watch.check("a")
    assert seen == [before] * 2
    assert (sys.getswitchinterval(), gc.isenabled(), gc.get_threshold()) == before
    assert [type(x) for x in watch.poll()] == [Version, Rejected]


def test_a_limits_edit_planned_in_the_watching_thread_gives_the_same_commands_as_planned_in_place(tmp_path,
                                                                                                  no_planning):
    """A lowered velocity limit: the watching thread plans the playing motion under it; set between ticks, the
    player takes that plan (planning nothing) and the commands are those of the edit planned in place, bit for
    bit."""
    edited = OFFSET_CONFIG.replace("velocity: 60", "velocity: 50", 1)

    def ahead(tuning, new):
        planned = tuning.prepare_config(new)
        assert planned is not None and planned.plan is not None and planned.motion is None
        no_planning()
        return planned

    in_place, _, said_in_place, *_ = _offset_run(tmp_path, [edited])
    cmds, _, said, warned, tuning, _ = _offset_run(tmp_path, [edited], ahead=ahead)
    assert said == said_in_place == ["joints.base.limits.velocity 60 -> 50"] and warned == []
    assert np.array_equal(cmds, in_place)
