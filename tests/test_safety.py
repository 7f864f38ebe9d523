"""SafetyFilter: its guarantees on any input, transparency, braking at targets and limits; JointLimits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.safety import SafetyFilter

# Three joints: a bounded hinge, an unbounded one, a slow slide with a narrow range.
LIMITS = JointLimits.build(lower=[-1.0, -np.inf, 0.0], upper=[1.5, np.inf, 0.1],
                           velocity=[2.0, 3.0, 0.05], acceleration=[10.0, 4.0, 0.5])
REL = 1e-9


def run(filt: SafetyFilter, desired, dts) -> np.ndarray:
    """The command sequence, shape (k, n), for desired rows and tick lengths."""
    return np.array([filt.apply(np.asarray(d, dtype=float), dt).copy() for d, dt in zip(desired, dts)])


def check_guarantees(limits: JointLimits, start, cmds, dts) -> None:
    """The three guarantees on a command sequence that starts at rest at ``start``."""
    dts = np.asarray(dts, dtype=float)[:, None]
    c = np.vstack([start, cmds])
    v = np.diff(c, axis=0) / dts
    acc = np.diff(np.vstack([np.zeros(c.shape[1]), v]), axis=0) / dts
    # Slack: the relative tolerance plus the rounding of differencing positions of this size.
    eps = 8 * np.finfo(float).eps * (1 + np.abs(c).max(axis=0))
    lo, up = limits.lower, limits.upper
    assert np.all(cmds >= lo - REL * np.abs(np.where(np.isfinite(lo), lo, 0)) - eps)
    assert np.all(cmds <= up + REL * np.abs(np.where(np.isfinite(up), up, 0)) + eps)
    assert np.all(np.abs(v) <= limits.velocity * (1 + REL) + eps / dts)
    assert np.all(np.abs(acc) <= limits.acceleration * (1 + REL) + 2 * eps / dts ** 2)


# ------------------------------------------------------------------------- guarantees on any input
_value = st.one_of(
    st.floats(-3.0, 3.0),                         # jumps, often beyond the limits
    st.just(math.nan), st.just(math.inf),
    st.floats(-0.05, 0.15),                       # inside the slide's range
)
# A desired sequence: runs of held or ramping values, so the filter sees targets, jumps and curves.
_run = st.tuples(st.lists(_value, min_size=3, max_size=3), st.integers(1, 60),
                 st.floats(-4.0, 4.0), st.booleans())


def _expand(runs):
    rows = []
    for values, length, slope, ramp in runs:
        for i in range(length):
            rows.append([x + (slope * i * 0.01 if ramp and math.isfinite(x) else 0.0) for x in values])
    return rows


@settings(max_examples=150, deadline=None)
@given(runs=st.lists(_run, min_size=1, max_size=8),
       start=st.tuples(st.floats(-1.0, 1.5), st.floats(-5.0, 5.0), st.floats(0.0, 0.1)),
       dt=st.sampled_from([0.002, 0.01, 0.02]))
def test_guarantees_hold_for_any_desired_sequence(runs, start, dt):
    desired = _expand(runs)
    filt = SafetyFilter(LIMITS, np.array(start))
    cmds = run(filt, desired, [dt] * len(desired))
    assert np.all(np.isfinite(cmds))
    check_guarantees(LIMITS, np.array(start), cmds, [dt] * len(desired))


@settings(max_examples=80, deadline=None)
@given(runs=st.lists(_run, min_size=1, max_size=6),
       factors=st.lists(st.floats(1.0, 5.0), min_size=1, max_size=400))
def test_guarantees_hold_with_late_ticks(runs, factors):
    """Ticks of varying length, none shorter than the first (a nominal period with late ticks)."""
    desired = _expand(runs)
    dts = [0.01] + [0.01 * factors[i % len(factors)] for i in range(len(desired) - 1)]
    start = np.array([0.2, 0.0, 0.05])
    filt = SafetyFilter(LIMITS, start)
    check_guarantees(LIMITS, start, run(filt, desired, dts), dts)


@settings(max_examples=80, deadline=None)
@given(runs=st.lists(_run, min_size=1, max_size=6), seed=st.integers(0, 2 ** 32 - 1),
       pinned=st.booleans())
def test_short_ticks_after_late_ones_keep_the_bounds(runs, seed, pinned):
    """A deadline loop: ticks woken late (jitter; 10 % by up to 95 % of a period) are followed by short
    ones. Position and velocity bounds hold; a tick's velocity change stays within a·max(dt, h)."""
    desired = _expand(runs)
    rng = np.random.default_rng(seed)
    T = 0.01
    k = np.arange(1, len(desired) + 1)
    late = np.abs(rng.normal(0, 0.02 * T, k.size)) + np.where(rng.random(k.size) < 0.1,
                                                                rng.uniform(0, 0.95 * T, k.size), 0)
    late = np.minimum(late, 0.99 * T)        # a tick wakes before the next deadline is due: ticks stay in order
    dts = np.diff(np.r_[0.0, k * T + late])
    start = np.array([0.2, 0.0, 0.05])
    filt = SafetyFilter(LIMITS, start, min_dt=T if pinned else None)
    cmds = run(filt, desired, dts.tolist())
    h = np.minimum.accumulate(dts) if not pinned else np.full(dts.size, T)
    h_before = np.r_[h[0], h[:-1]]
    c = np.vstack([start, cmds])
    v = np.diff(c, axis=0) / dts[:, None]
    dv = np.abs(np.diff(np.vstack([np.zeros(3), v]), axis=0))
    eps = 1e-12 * (1 + np.abs(c).max()) / dts[:, None]
    assert np.all(cmds >= LIMITS.lower - 1e-12) and np.all(cmds <= LIMITS.upper + 1e-12)
    assert np.all(np.abs(v) <= LIMITS.velocity * (1 + REL) + eps)
    allowed = LIMITS.acceleration * np.maximum(dts, h_before)[:, None]
    assert np.all(dv <= allowed * (1 + REL) + 2 * eps)


def test_start_outside_the_limits_is_brought_inside_smoothly():
    start = np.array([2.0, 0.0, 0.1])
    filt = SafetyFilter(LIMITS, start)
    cmds = run(filt, [[1.6, 0.0, 0.1]] * 200, [0.01] * 200)
    v = np.diff(np.vstack([start, cmds]), axis=0) / 0.01
    acc = np.diff(np.vstack([np.zeros(3), v]), axis=0) / 0.01
    assert np.all(np.diff(cmds[:, 0]) <= 1e-15)  # never moves further out
    assert cmds[-1, 0] == 1.5                    # inside (at the limit, the clamped target)
    assert np.all(np.abs(v) <= LIMITS.velocity * (1 + REL))
    assert np.all(np.abs(acc) <= LIMITS.acceleration * (1 + REL) + 1e-9)


# ------------------------------------------------------------------------------------ transparency
@settings(max_examples=100, deadline=None)
@given(acc=st.lists(st.floats(-0.95, 0.95), min_size=2, max_size=300), dt=st.sampled_from([0.005, 0.01]))
def test_feasible_input_passes_unchanged(acc, dt):
    """Random bounded accelerations, velocities kept in range: output == input, bit for bit."""
    lim = JointLimits.build([-np.inf] * 2, [np.inf] * 2, [1.0, 2.0], [5.0, 8.0])
    p, v = np.array([0.3, -0.2]), np.zeros(2)
    start = p.copy()
    desired = []
    for a in acc:
        vn = np.clip(v + np.array([a, -a]) * lim.acceleration * dt, -0.95 * lim.velocity, 0.95 * lim.velocity)
        p = p + vn * dt
        v = vn
        desired.append(p.copy())
    filt = SafetyFilter(lim, start)
    out = run(filt, desired, [dt] * len(desired))
    assert np.array_equal(out, np.array(desired))
    assert filt.events == []


def test_full_braking_onto_a_limit_passes_unchanged():
    """Accelerate and brake at exactly the limits, arriving at the upper limit: feasible, so unchanged."""
    dt, a, up = 0.01, 10.0, 1.5
    lim = JointLimits.build([-1.0], [up], [2.0], [a])
    m = 12
    # Velocities 1..m..1 times a·dt, ending exactly on `up` (built backwards from the limit).
    steps = [i * a * dt * dt for i in list(range(1, m + 1)) + list(range(m - 1, 0, -1))]
    pos = up - np.cumsum(steps[::-1])[::-1]
    desired = np.r_[pos[1:], [up] * 20][:, None]
    filt = SafetyFilter(lim, np.array([pos[0]]))
    out = run(filt, desired, [dt] * len(desired))
    assert np.array_equal(out, desired)


def test_smooth_curve_within_limits_passes_unchanged():
    lim = JointLimits.build([-1.0], [1.0], [2.0], [10.0])
    t = np.arange(1, 400) * 0.01
    desired = (0.5 * (1 - np.cos(2.0 * t)))[:, None]  # velocity ≤ 1, acceleration ≤ 2, starts at rest
    filt = SafetyFilter(lim, np.zeros(1))
    assert np.array_equal(run(filt, desired, [0.01] * t.size), desired)


# ------------------------------------------------------------------------------ tracking a step
@pytest.mark.parametrize("target", [0.9, -0.37, 0.013, 2e-5])
@pytest.mark.parametrize("dt", [0.01, 0.004])
def test_step_is_tracked_without_overshoot_and_settles_exactly(target, dt):
    lim = JointLimits.build([-1.0], [1.0], [2.0], [10.0])
    filt = SafetyFilter(lim, np.zeros(1))
    k = 400
    out = run(filt, [[target]] * k, [dt] * k)[:, 0]
    check_guarantees(lim, np.zeros(1), out[:, None], [dt] * k)
    prog = out * np.sign(target)
    assert np.all(np.diff(prog) >= 0)            # monotone approach: no overshoot, no chatter
    assert np.all(prog <= abs(target))
    arrive = int(np.argmax(out == target))
    assert out[arrive] == target and np.all(out[arrive:] == target)
    # Time-optimal up to the discrete steps: the continuous bang-bang time plus two ticks.
    d, vm, a = abs(target), 2.0, 10.0
    t_opt = 2 * math.sqrt(d / a) if d < vm * vm / a else d / vm + vm / a
    assert (arrive + 1) * dt <= t_opt + 2 * dt


def test_target_jumping_behind_a_moving_joint_overshoots_once_then_settles():
    lim = JointLimits.build([-5.0], [5.0], [2.0], [10.0])
    dt = 0.01
    filt = SafetyFilter(lim, np.zeros(1))
    ramp = [[2.0 * dt * (i + 1)] for i in range(60)]       # full speed upwards, reached through the ramp
    run(filt, ramp, [dt] * 60)
    p_jump = filt.state[0][0]
    out = run(filt, [[p_jump]] * 300, [dt] * 300)[:, 0]  # the target jumps back to where the joint is
    err = out - p_jump
    signs = np.sign(err[np.abs(err) > 0])
    assert np.count_nonzero(np.diff(signs)) <= 1    # one unavoidable overshoot, no oscillation
    assert out[-1] == p_jump and np.all(out[-50:] == p_jump)


def test_at_rest_on_target_stays_bitwise():
    filt = SafetyFilter(LIMITS, np.array([0.25, -3.0, 0.07]))
    out = run(filt, [[0.25, -3.0, 0.07]] * 100, [0.01] * 100)
    assert np.all(out == np.array([0.25, -3.0, 0.07]))


# ----------------------------------------------------------------------------- position limits
def test_brakes_before_a_limit_and_stops_on_it():
    lim = JointLimits.build([-1.0], [1.0], [2.0], [10.0])
    dt = 0.01
    desired = [[min(3.0, -0.9 + 2.0 * dt * (i + 1))] for i in range(300)]  # runs through the limit at full speed
    filt = SafetyFilter(lim, np.array([-0.9]))
    out = run(filt, desired, [dt] * 300)
    check_guarantees(lim, np.array([-0.9]), out, [dt] * 300)
    assert out.max() == 1.0 and np.all(out[-50:] == 1.0)
    v = np.diff(np.r_[-0.9, out[:, 0]]) / dt
    dist = 1.0 - out[:, 0]
    # In the discrete sense: after each move one can still stop tick by tick at a·dt per tick.
    assert np.all(v <= np.sqrt(2 * 10.0 * dist) + 10.0 * dt + 1e-9)
    kinds = {(e.joint, e.kind) for e in filt.events}
    assert (0, "position") in kinds


def test_nan_holds_the_last_desired_and_is_reported_once():
    names = ["a", "b", "c"]
    seen = []
    filt = SafetyFilter(LIMITS, np.array([0.0, 0.0, 0.05]), names=names, on_event=seen.append)
    out = run(filt, [[0.0, 0.0, 0.05], [math.nan, 0.0, 0.05], [math.nan, 0.0, 0.05]], [0.01] * 3)
    assert np.all(out[:, 0] == 0.0)
    assert [(e.joint, e.kind, e.name, e.tick) for e in filt.events] == [(0, "nan", "a", 1)]
    assert seen == filt.events
    assert "joint 'a': desired position is not a number" in str(filt.events[0])


def test_events_once_per_joint_and_kind_with_values():
    filt = SafetyFilter(LIMITS, np.zeros(3), names=["base", "elbow", "lift"])
    run(filt, [[1.7, 0.0, 0.0], [1.9, 0.0, 0.0], [-2.0, 0.0, 0.0]], [0.01] * 3)
    ev = {(e.joint, e.kind): e for e in filt.events}
    assert set(ev) == {(0, "position"), (0, "velocity"), (0, "acceleration")}
    assert ev[0, "position"].value == 1.7 and ev[0, "position"].limit == 1.5
    assert ev[0, "velocity"].value == pytest.approx(150.0) and ev[0, "velocity"].limit == 2.0
    assert "joint 'base': desired position 1.7 SI above the limit 1.5 SI" in str(ev[0, "position"])


def test_state_and_reset():
    filt = SafetyFilter(LIMITS, np.zeros(3))
    filt.apply(np.array([1.0, 1.0, 0.1]), 0.01)
    p, v = filt.state
    assert np.allclose(v, LIMITS.acceleration * 0.01) and np.allclose(p, v * 0.01)
    filt.reset(np.array([0.5, 0.5, 0.05]))
    p, v = filt.state
    assert np.all(p == [0.5, 0.5, 0.05]) and np.all(v == 0)
    with pytest.raises(ValueError):
        filt.apply(np.zeros(3), 0.0)
    with pytest.raises(ValueError):
        filt.reset(np.zeros(2))


# ---------------------------------------------------------------------------------- JointLimits
def test_joint_limits_validate_and_are_read_only():
    lim = JointLimits.build([-1, -np.inf], [1, np.inf], [1, 2], [3, 4])
    assert lim.n_joints == 2 and lim.lower.dtype == float
    with pytest.raises(ValueError):
        lim.lower[0] = 5.0
    for bad in (dict(lower=[1.0], upper=[1.0]), dict(lower=[np.nan], upper=[1.0]),
                dict(velocity=[0.0]), dict(velocity=[np.inf]), dict(acceleration=[-1.0]),
                dict(velocity=[1.0, 2.0])):
        args = dict(lower=[-1.0], upper=[1.0], velocity=[1.0], acceleration=[1.0]) | bad
        with pytest.raises(ValueError, match="limit|joints"):
            JointLimits.build(**args)


def test_uneven_ticks_on_a_smooth_curve_raise_no_event():
    """A late tick then a short one: the desired's second difference uses the mean tick, no false alarm."""
    lim = JointLimits.build([-1.0], [1.0], [2.0], [10.0])
    dts = [0.01] + [0.019, 0.001] * 100
    t = np.cumsum(dts)
    desired = (0.25 * (1 - np.cos(4.0 * t)))[:, None]  # acceleration ≤ 4 of 10
    filt = SafetyFilter(lim, np.zeros(1))
    cmds = run(filt, desired, dts)
    assert filt.events == []
    assert np.max(np.abs(cmds - desired)) < 1e-3


def test_settled_only_once_at_rest_on_the_target():
    lim = JointLimits.build([-1.0], [1.0], [2.0], [10.0])
    f = SafetyFilter(lim, np.array([0.0]))
    assert f.settled                                   # starts at rest where it is
    target = np.array([0.5])
    ticks = 0
    while True:
        f.apply(target, 0.01)
        ticks += 1
        if f.settled:
            break
        assert ticks < 1000
    position, velocity = f.state
    assert position[0] == 0.5 and velocity[0] == 0.0 and ticks > 10


def test_a_desired_value_on_a_limit_within_rounding_is_clamped_without_an_event():
    """A key that sits on a limit evaluates a few ulps beyond it between ticks: clamped, but no warning."""
    events = []
    filt = SafetyFilter(LIMITS, np.array([1.5, 0.0, 0.1]), on_event=events.append)
    for _ in range(3):
        cmd = filt.apply(np.array([1.5 + 4e-16, 0.0, 0.1 + 1e-17]), 0.01)
    assert events == [] and cmd[0] == 1.5 and cmd[2] == 0.1
    filt.apply(np.array([1.5 + 1e-6, 0.0, 0.1]), 0.01)
    assert [(e.kind, e.joint) for e in events] == [("position", 0)]


# ------------------------------------------------------------------------- the fast path
class _FullLaw(SafetyFilter):
    """The filter without the law's early exit for its common case: every tick through steps 1-3."""

    def _on_course(self, dl, dt, inv_dt):
        return False


class _Counting(SafetyFilter):
    """The filter as it is, counting the ticks its early exit took."""

    taken = 0

    def _on_course(self, dl, dt, inv_dt):
        on = super()._on_course(dl, dt, inv_dt)
        self.taken += on
        return on


def _same_as_full_law(limits, start, desired, dts) -> int:
    """Runs ``desired`` through a filter and through :class:`_FullLaw`; asserts the commands, state and
    events are the same bit for bit; returns how many (tick, joint) pairs took the early exit."""
    fast, full = _Counting(limits, start), _FullLaw(limits, start)
    for d, dt in zip(desired, dts):
        a = fast.apply(np.asarray(d, dtype=float), dt)
        b = full.apply(np.asarray(d, dtype=float), dt)
        assert np.array_equal(a, b), (a, b)
        for x, y in zip(fast.state, full.state):
            assert np.array_equal(x, y)
        assert fast.settled == full.settled
        assert np.array_equal(fast.stopping_point(), full.stopping_point())
    assert fast.events == full.events
    return fast.taken


@settings(max_examples=150, deadline=None)
@given(runs=st.lists(_run, min_size=1, max_size=8),
       start=st.tuples(st.floats(-1.0, 1.5), st.floats(-5.0, 5.0), st.floats(0.0, 0.1)),
       dt=st.sampled_from([0.002, 0.01, 0.02]), late=st.integers(0, 400))
def test_fast_path_sends_what_the_full_law_sends(runs, start, dt, late):
    """Any input, one late tick somewhere: commands, state and events bit for bit those of the full law. The
    input starts by holding the start pose for 5 ticks, on course from the second tick when the start is inside
    the limits, so those examples exercise the early exit."""
    desired = [list(start)] * 5 + _expand(runs)
    dts = [dt * (3 if i == late + 5 else 1) for i in range(len(desired))]
    inside = all(lo <= x <= up for x, lo, up in zip(start, LIMITS.lower, LIMITS.upper))
    assert _same_as_full_law(LIMITS, np.array(start), desired, dts) >= 4 * inside


@settings(max_examples=100, deadline=None)
@given(acc=st.lists(st.sampled_from([-1.0, 1.0, 0.0, 1.0000001, -1.0000001]), min_size=2, max_size=300),
       edge=st.floats(0.0, 0.3))
def test_fast_path_at_the_edges_of_the_window(acc, edge):
    """Accelerations and speeds on and just past their limits, starting near a position limit: the full law's
    commands bit for bit."""
    lim = JointLimits.build([-1.0], [1.0], [1.0], [5.0])
    dt = 0.01
    p, v = 1.0 - edge, 0.0
    desired = []
    for a in acc:
        v = max(-1.0000001, min(1.0000001, v + a * 5.0 * dt))
        p = p + v * dt
        desired.append([p])
    taken = _same_as_full_law(lim, np.array([1.0 - edge]), desired, [dt] * len(desired))
    assert 0 <= taken <= len(desired) - 1            # never on the first tick (no previous tick length)
    if edge > 0.2 and acc[:2] == [0.0, 0.0]:         # at rest, far from the limit: the second tick is on course
        assert taken >= 1


def test_fast_path_carries_a_feasible_motion():
    """A slow motion from rest passes unchanged, all but its first tick on the fast path (the first has no
    previous tick length to compare); the slide leaves its lower limit and comes back close to it."""
    t = np.arange(700) * 0.01
    desired = np.stack([0.3 * (1 - np.cos(t)), -0.5 * (1 - np.cos(0.7 * t)), 0.01 * (1 - np.cos(t))], axis=1)
    assert _same_as_full_law(LIMITS, desired[0], desired, [0.01] * len(desired)) == len(desired) - 1
    filt = SafetyFilter(LIMITS, desired[0])
    assert np.array_equal(run(filt, desired, [0.01] * len(desired)), desired)


def test_fast_path_follows_limits_changed_while_playing():
    """Limits lowered and raised between ticks (live tuning): the full law's commands bit for bit, the fast
    path using the new limits at once."""
    t = np.arange(600) * 0.01
    desired = np.stack([0.6 * (1 - np.cos(t)), -0.5 * (1 - np.cos(0.7 * t)), 0.01 * (1 - np.cos(t))], axis=1)
    slow = JointLimits.build(lower=[-1.0, -np.inf, 0.0], upper=[1.0, np.inf, 0.1],
                             velocity=[0.3, 3.0, 0.05], acceleration=[0.4, 4.0, 0.5])
    fast, full = SafetyFilter(LIMITS, desired[0]), _FullLaw(LIMITS, desired[0])
    for i, d in enumerate(desired):
        if i in (10, 400):
            for f in (fast, full):
                f.set_limits(slow if i == 10 else LIMITS)
        assert np.array_equal(fast.apply(d, 0.01), full.apply(d, 0.01))
        for x, y in zip(fast.state, full.state):
            assert np.array_equal(x, y)
    assert fast.events == full.events
    assert any(e.kind == "velocity" for e in fast.events)
