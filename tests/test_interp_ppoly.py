"""PPoly evaluation paths (array, one-time, derivatives, outside the span) against scipy's PPoly; extrema."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline
from scipy.interpolate import PPoly as SciPPoly

from servotween.interp import InterpolationError, PPoly, RungeWarning, linear, polynomial, stack, step
from servotween.interp.hermite import HERMITE_BASIS, cubic_hermite


@pytest.fixture
def curve():
    rng = np.random.default_rng(7)
    x = np.cumsum(rng.uniform(0.1, 1.5, 13))
    c = rng.normal(size=(6, 12, 4))
    return PPoly(c, x), SciPPoly(c, x)


def test_array_and_one_time_evaluation_match_scipy(curve):
    ours, ref = curve
    t = np.random.default_rng(1).uniform(ours.span[0], ours.span[1], 1000)
    for nu in (0, 1, 2, 3):
        np.testing.assert_allclose(ours(t, nu), ref(t, nu), rtol=1e-12, atol=1e-12)
    out = np.empty(4)
    for ti in t[:50]:
        np.testing.assert_allclose(ours.at(float(ti), out), ref(ti), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ours(ti), ref(ti), rtol=1e-12, atol=1e-12)


def test_holds_end_values_outside_and_derivatives_vanish(curve):
    ours, ref = curve
    x0, x1 = ours.span
    t = np.array([x0 - 3.0, x0, x1, x1 + 3.0])
    np.testing.assert_allclose(ours(t), ref(np.array([x0, x0, x1, x1])), rtol=1e-12)
    np.testing.assert_array_equal(ours(t[[0, 3]], 1), 0.0)
    np.testing.assert_allclose(ours.at(x1 + 1.0), ref(x1), rtol=1e-12)


def test_scaled_and_selected_derivatives_stay_zero_outside_the_span():
    v = linear([0.0, 1.0], [[1.0, 0.0], [3.0, 4.0]]).derivative()
    np.testing.assert_array_equal(v.scaled(2.0)([0.5, 2.0]), [[4.0, 8.0], [0.0, 0.0]])
    np.testing.assert_array_equal(v.select([1])([0.5, 2.0]), [[4.0], [0.0]])


@pytest.mark.parametrize("p", [step([0.0, 1.0], [2.0, 3.0]), linear([0.0, 1.0], [2.0, 3.0]).derivative()])
def test_a_nan_time_gives_nan_on_every_path(p):
    assert np.isnan(p.at(np.nan)).all() and np.isnan(p(np.nan)).all()
    assert np.isnan(p.at(np.nan, np.zeros(1))).all()
    np.testing.assert_array_equal(p(np.array([np.nan, 0.5])), [[np.nan], p.at(0.5)])


def test_repeated_calls_of_different_sizes_and_shapes_reuse_no_stale_scratch(curve):
    ours, ref = curve
    rng = np.random.default_rng(2)
    for n in (5, 1000, 5, 1, 37, 1000):
        t = rng.uniform(*ours.span, n)
        np.testing.assert_allclose(ours(t), ref(t), rtol=1e-12, atol=1e-12)
    grid = rng.uniform(*ours.span, (3, 5))
    assert ours(grid).shape == (3, 5, 4)
    np.testing.assert_allclose(ours(grid).reshape(15, 4), ref(grid.ravel()), rtol=1e-12, atol=1e-12)
    first = ours(t)
    ours(t + 0.01)
    np.testing.assert_allclose(first, ref(t), rtol=1e-12, atol=1e-12)   # results are never overwritten


def test_concurrent_calls_do_not_share_scratch(curve):
    ours, ref = curve
    rng = np.random.default_rng(3)
    ts = [rng.uniform(*ours.span, 2000) for _ in range(4)]
    errors = []

    def work(t):
        for _ in range(20):
            if not np.allclose(ours(t), ref(t), rtol=1e-12, atol=1e-12):
                errors.append(t)

    threads = [threading.Thread(target=work, args=(t,)) for t in ts]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors


def test_cubic_hermite_equals_the_basis_matrix_form():
    rng = np.random.default_rng(4)
    x = np.cumsum(rng.uniform(0.2, 2.0, 6))
    y, m = rng.normal(size=(6, 2)), rng.normal(size=(6, 2))
    p = cubic_hermite(x, y, m)
    for i in range(5):
        h = x[i + 1] - x[i]
        g = np.stack([y[i], y[i + 1], h * m[i], h * m[i + 1]])
        for u in (0.0, 0.3, 0.8, 1.0):
            expect = np.array([u ** 3, u ** 2, u, 1.0]) @ HERMITE_BASIS.T @ g
            np.testing.assert_allclose(p.at(x[i] + u * h), expect, rtol=1e-12, atol=1e-12)


def test_bad_breakpoints_are_rejected():
    with pytest.raises(InterpolationError, match="strictly increasing"):
        PPoly(np.zeros((2, 2, 1)), [0.0, 1.0, 1.0])


def test_extrema_over_an_interval():
    s = step([0.0, 1.0, 2.0], [0.0, 5.0, 10.0])
    e = s.extrema(0.0, 1.0)                       # ends at a key: the step's value there is the next key's
    assert (e.max[0], e.t_max[0], e.min[0], e.t_min[0]) == (5.0, 1.0, 0.0, 0.0)
    assert s.extrema(0.2, 0.7).max[0] == 0.0      # inside one segment
    rng = np.random.default_rng(5)
    x = np.cumsum(rng.uniform(0.2, 2.0, 6))
    p = cubic_hermite(x, rng.normal(size=(6, 2)), rng.normal(size=(6, 2)))
    for t0, t1 in ((x[1] + 0.1 * (x[2] - x[1]), x[1] + 0.8 * (x[2] - x[1])), (x[1], x[3]), (x[0] - 1, x[2])):
        e = p.extrema(t0, t1)
        v = p(np.linspace(t0, t1, 20001))
        np.testing.assert_allclose(e.max, v.max(axis=0), atol=1e-6)
        np.testing.assert_allclose(e.min, v.min(axis=0), atol=1e-6)
        assert np.all((e.t_min >= t0) & (e.t_min <= t1) & (e.t_max >= t0) & (e.t_max <= t1))
    before = p.extrema(x[0] - 3, x[0] - 1)        # wholly before the span: the first pose, at a time inside
    np.testing.assert_array_equal(before.max, p(x[0]))
    np.testing.assert_array_equal(before.t_min, x[0] - 3)
    v = linear([0.0, 1.0], [1.0, 3.0]).derivative()            # velocity 2 inside, 0 outside the span
    assert v.extrema().min[0] == 2.0
    assert (v.extrema(-1.0, 0.5).min[0], v.extrema(-1.0, 0.5).t_min[0]) == (0.0, -1.0)
    assert (v.extrema(0.5, 2.0).min[0], v.extrema(0.5, 2.0).t_min[0]) == (0.0, 2.0)
    assert v.extrema(-3.0, -2.0).max[0] == 0.0
    with pytest.raises(InterpolationError, match="interval is empty"):
        p.extrema(2.0, 1.0)
    with pytest.raises(InterpolationError, match="must be numbers"):
        p.extrema(np.nan, 1.0)


def test_extrema_of_high_degree_segments_do_not_depend_on_the_time_unit():
    y = np.array([0.0, 1.0, -1.0, 2.0, 0.0, 1.0, -2.0, 1.0, 0.0])
    with pytest.warns(RungeWarning):
        unit = polynomial(np.linspace(0.0, 1.0, 9), y).extrema()
    with pytest.warns(RungeWarning):
        long = polynomial(np.linspace(0.0, 1e5, 9), y).extrema()   # keys 12,500 s apart
    np.testing.assert_allclose([long.min, long.max], [unit.min, unit.max], rtol=1e-9)
    np.testing.assert_allclose([long.t_min, long.t_max], [1e5 * unit.t_min, 1e5 * unit.t_max], rtol=1e-9)


def test_keys_come_out_exactly_at_their_times_also_after_stacking():
    # Values whose last-segment sum does not round back to the key (found on the demo: 4.26e-14 for 0).
    rng = np.random.default_rng(11)
    x = np.cumsum(rng.uniform(0.1, 1.0, 8))
    y = rng.normal(scale=50.0, size=(8, 3))
    y[-1] = 0.0
    from servotween.interp import catmull_rom, cubic_spline, pchip, quintic_hermite
    curves = [catmull_rom(x, y), pchip(x, y), cubic_spline(x, y), linear(x, y),
              quintic_hermite(x, y, rng.normal(size=(8, 3)), rng.normal(size=(8, 3)))]
    for p in curves:
        np.testing.assert_array_equal(p(x), y)
        np.testing.assert_array_equal(p.at(float(x[-1])), y[-1])
        np.testing.assert_array_equal(p(x[-1] + 1.0), y[-1])
        np.testing.assert_array_equal(p.extrema(x[-1], x[-1]).max, y[-1])
        # the curve ends at its last key while another goes on (and starts later): still exact
        other = linear([x[0] - 1.0, x[2] + 0.05, x[-1] + 2.0], [[0.0], [1.0], [2.0]])
        s = stack([p, other])
        np.testing.assert_array_equal(s(x)[:, :3], y)
        np.testing.assert_array_equal(s(x[-1] + 1.0)[:3], y[-1])
        np.testing.assert_array_equal(s.at(float(x[-1])), s(x[-1]))


def test_stack_re_expands_high_degrees_without_overflow():
    # Degree 99 on segments 0.01 s long: coefficients in seconds reach 1e198; derivative factors (99! ≈ 9e155)
    # would overflow them, which a Taylor shift by synthetic division never needs.
    rng = np.random.default_rng(12)
    c = rng.normal(size=(100, 3, 1)) * (100.0 ** np.arange(99, -1, -1))[:, None, None]
    p = PPoly(c, [0.0, 0.01, 0.02, 0.03])
    other = linear([0.0025, 0.0075, 0.024], [0.0, 1.0, 0.0])
    s = stack([p, other])
    assert np.all(np.isfinite(s.c))
    t = np.linspace(0.0, 0.03, 301)
    ref = SciPPoly(c[:, :, 0], p.x)(t)
    np.testing.assert_allclose(s(t)[:, 0], ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


@pytest.mark.parametrize("t0, t1", [(0.35, 4.2), (None, 2.0), (3.0, None), (None, None)],
                         ids=["inside", "from the start", "to the end", "all"])
def test_cropped_matches_scipy_inside_and_holds_outside(curve, t0, t1):
    ours, ref = curve
    a = ours.span[0] if t0 is None else ours.span[0] + t0
    b = ours.span[1] if t1 is None else ours.span[0] + t1
    part = ours.cropped(a, b)
    assert part.span == (a, b) and part.n_channels == 4
    t = np.random.default_rng(3).uniform(a, b, 500)
    for nu in (0, 1, 2, 3):
        np.testing.assert_allclose(part(t, nu), ref(t, nu), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(part([a - 1.0, b + 1.0]), ref([a, b]), rtol=1e-9, atol=1e-9)   # held outside
    inner = ours.x[(ours.x > a) & (ours.x < b)]
    np.testing.assert_array_equal(part.x, np.concatenate([[a], inner, [b]]))               # its own breakpoints
    e, r = part.extrema(), ours.extrema(a, b)
    np.testing.assert_allclose(e.min, r.min, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(e.max, r.max, rtol=1e-9, atol=1e-12)


def test_cropped_keeps_a_step_at_its_end_as_a_jump():
    p = step([0.0, 1.0, 2.0], [0.0, 5.0, 7.0])
    part = p.cropped(0.5, 1.0)                       # ends at the key where the value steps to 5
    assert part(1.0)[0] == 5.0 and part(0.999)[0] == 0.0
    t, jump = part.jumps()
    assert t.tolist() == [1.0] and jump[:, 0].tolist() == [5.0]    # a jump at an inner breakpoint, as at a last key
    smooth = linear([0.0, 1.0, 2.0], [0.0, 5.0, 7.0]).cropped(0.5, 1.0)
    assert smooth.span == (0.5, 1.0) and smooth(1.0)[0] == 5.0        # no jump: no hold piece
    with pytest.raises(InterpolationError, match="t0 < t1"):
        p.cropped(1.0, 1.0)


# ------------------------------------------------------------------------ bulk evaluation (merge walk)
def _oracle(ours: PPoly, t: np.ndarray, nu: int = 0) -> np.ndarray:
    """scipy's PPoly on the same coefficients, with this package's rule outside the span (ends held,
    derivatives zero there)."""
    ref = SciPPoly(ours.c, ours.x)
    x0, x1 = ours.span
    y = ref(np.clip(t, x0, x1), nu)
    if nu:
        y[(t < x0) | (t > x1)] = 0.0
    y[np.isnan(t)] = np.nan
    return y


def test_long_tracks_match_scipy_in_sorted_and_shuffled_order():
    # 5,000 keys, 300,000 times over several chunks, some before and after the span and some on keys.
    rng = np.random.default_rng(21)
    x = np.cumsum(rng.uniform(0.01, 0.2, 5000))
    y, m = rng.normal(size=(5000, 3)), rng.normal(size=(5000, 3))
    p = cubic_hermite(x, y, m)
    t = np.sort(np.concatenate([rng.uniform(x[0] - 1.0, x[-1] + 1.0, 300_000), x[::7], [x[-1]] * 3]))
    scale = np.abs(y).max() + np.abs(m).max()
    for nu in (0, 1, 2):
        expect = _oracle(p, t, nu)
        np.testing.assert_allclose(p(t, nu), expect, rtol=1e-12, atol=1e-12 * scale)
        shuffled = rng.permutation(t.size)
        np.testing.assert_allclose(p(t[shuffled], nu), expect[shuffled], rtol=1e-12, atol=1e-12 * scale)
    np.testing.assert_allclose(p(t), CubicHermiteSpline(x, y, m)(np.clip(t, x[0], x[-1])),
                               rtol=1e-12, atol=1e-12 * scale)


def test_the_order_of_the_times_does_not_change_a_single_bit():
    rng = np.random.default_rng(22)
    x = np.cumsum(rng.uniform(0.05, 1.0, 400))
    c = rng.normal(size=(6, 399, 2))
    p = PPoly(c, x)
    t = rng.uniform(x[0] - 2.0, x[-1] + 2.0, 20_000)
    t[::97] = x[rng.integers(0, 400, t[::97].size)]              # on keys
    t[5::101] = t[4::101][: t[5::101].size]                      # repeated times
    t[[3, 50, 700]] = [np.nan, np.inf, -np.inf]
    s = np.sort(t)
    perm = rng.permutation(t.size)
    for nu in (0, 1):
        np.testing.assert_array_equal(p(s[perm], nu), p(s, nu)[perm])
        np.testing.assert_array_equal(p(t, nu)[[3, 50, 700]], [[np.nan] * 2, p(x[-1] + 1.0, nu), p(x[0] - 1.0, nu)])
        expect = _oracle(p, t, nu)
        np.testing.assert_allclose(p(t, nu), expect, rtol=1e-12, atol=1e-12 * np.nanmax(np.abs(expect)))


def test_few_times_on_a_long_track_and_many_times_in_one_segment():
    rng = np.random.default_rng(23)
    x = np.cumsum(rng.uniform(0.05, 0.5, 20_000))
    c = rng.normal(size=(4, 19_999, 5))
    p = PPoly(c, x)
    keys = [10, 5000, 15000]
    few = np.sort(np.concatenate([rng.uniform(x[0], x[-1], 7), x[keys]]))  # breakpoints outnumber times
    np.testing.assert_allclose(p(few), _oracle(p, few), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(p(few)[np.isin(few, x)], c[-1, keys])    # a key: its segment's start
    dense = np.linspace(x[100], x[101], 50_000)                    # every time in one or two segments
    np.testing.assert_allclose(p(dense), _oracle(p, dense), rtol=1e-12, atol=1e-12)
    one = p(np.array([x[5000]]))
    np.testing.assert_array_equal(one, c[-1, 5000][None])          # a key time: the segment's constant term


def test_derivative_curves_take_the_last_segment_at_the_span_end_and_zero_beyond():
    rng = np.random.default_rng(24)
    x = np.cumsum(rng.uniform(0.2, 1.0, 9))
    p = cubic_hermite(x, rng.normal(size=(9, 2)), rng.normal(size=(9, 2)))
    v = p.derivative()
    t = np.array([x[0] - 1.0, x[0], x[-1], x[-1] + 1e-9, x[-1] + 1.0])
    ref = SciPPoly(v.c, v.x)
    np.testing.assert_allclose(v(t)[[1, 2]], ref(t[[1, 2]]), rtol=1e-12)
    np.testing.assert_array_equal(v(t)[[0, 3, 4]], 0.0)
    np.testing.assert_array_equal(v(t)[2], v.at(float(x[-1])))


def test_empty_and_shaped_times_and_coefficients_in_any_memory_order():
    rng = np.random.default_rng(25)
    x = np.cumsum(rng.uniform(0.2, 1.0, 30))
    c = rng.normal(size=(4, 29, 3))
    p, pf = PPoly(c, x), PPoly(np.asfortranarray(c), x)
    assert p(np.array([])).shape == (0, 3)
    t = rng.uniform(x[0], x[-1], (40, 25))
    assert p(t).shape == (40, 25, 3)
    np.testing.assert_array_equal(pf(t), p(t))
    np.testing.assert_allclose(p(t).reshape(-1, 3), _oracle(p, t.ravel()), rtol=1e-12, atol=1e-12)


def test_one_pair_out_of_order_anywhere_is_found():
    from servotween.interp.ppoly import _CHUNK
    x = np.linspace(0.0, 10.0, 11)
    p = cubic_hermite(x, np.arange(11.0) ** 2, np.zeros(11))
    base = np.linspace(-1.0, 11.0, 3 * 8 * _CHUNK)
    for k in (1, 8 * _CHUNK - 1, 8 * _CHUNK, 8 * _CHUNK + 1, base.size - 1):   # around the check's slices
        t = base.copy()
        t[k - 1], t[k] = t[k], t[k - 1]
        np.testing.assert_allclose(p(t), _oracle(p, t), rtol=1e-12, atol=1e-12)
        t[k] = -0.5                                                        # a time before the span
        np.testing.assert_allclose(p(t), _oracle(p, t), rtol=1e-12, atol=1e-12)


def test_one_time_evaluation_is_the_array_evaluation_bit_for_bit():
    # at() (the control loop's one time per tick, on Python floats) and __call__ (numpy over arrays of times) are
    # one Horner's rule: the same values, to the last bit, on segments, at breakpoints, outside, derivatives too.
    rng = np.random.default_rng(11)
    for _ in range(100):
        m, d, k = int(rng.integers(1, 6)), int(rng.integers(1, 7)), int(rng.integers(0, 6))
        x = np.cumsum(rng.uniform(0.1, 2.0, m + 1))
        p = PPoly(rng.normal(size=(k + 1, m, d)), x)
        t = np.concatenate([rng.uniform(x[0] - 1, x[-1] + 1, 40), x])
        for curve in (p, p.derivative(1), p.derivative(2)):
            out = np.empty(d)
            for ti in t:
                expected = curve(np.array([ti]))[0]
                assert np.array_equal(curve.at(float(ti)), expected)
                assert np.array_equal(curve.at(float(ti), out), expected)
