"""Speed of servotween.interp against scipy.interpolate, side by side in one process.

Run:  python bench/bench_interp.py [--repeats N]

Cases (targets: ratio ours/scipy <= 1.0):
  (a) one time, all joints: PPoly.at(t) on a 20-channel, 200-key curve vs CubicHermiteSpline(t_scalar);
  (b) 10,000 times x 20 joints: PPoly(t) vs CubicHermiteSpline(t) on the same array;
  (c) build a natural cubic spline for 20 joints x 1,000 keys: cubic_spline vs CubicSpline;
  (d) a long track: 10^6 sorted times on 10^5 keys, 1 joint and 6 joints: PPoly(t) vs CubicHermiteSpline(t);
  (e) the same times shuffled (no target: reported).
Each timing is the best of many batches of calls (time.perf_counter), ours and scipy's batches alternating;
(d) and (e) time one call per batch.
"""

from __future__ import annotations

import argparse

import numpy as np
import scipy
from scipy.interpolate import CubicHermiteSpline, CubicSpline

from servotween.interp.cubic_spline import cubic_spline
from servotween.interp.hermite import cubic_hermite
from _common import best_pair, machine


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=51, help="batches per timing (best taken)")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    R = args.repeats

    x = np.cumsum(rng.uniform(0.05, 0.5, 200))
    y = rng.normal(size=(200, 20))
    m = rng.normal(size=(200, 20))
    ours, ref = cubic_hermite(x, y, m), CubicHermiteSpline(x, y, m)
    t1 = float(x[0] + 0.437 * (x[-1] - x[0]))
    out = np.empty(20)
    assert np.allclose(ours.at(t1), ref(t1), rtol=1e-12, atol=1e-12)
    rows = [("(a) at(t), 20 joints x 200 keys",
             *best_pair(lambda: ours.at(t1, out), lambda: ref(t1), 2000, R))]

    tt = rng.uniform(x[0], x[-1], 10_000)
    assert np.allclose(ours(tt), ref(tt), rtol=1e-12, atol=1e-12)
    rows.append(("(b) 10,000 times x 20 joints",
                 *best_pair(lambda: ours(tt), lambda: ref(tt), 20, R)))

    xs = np.cumsum(rng.uniform(0.05, 0.5, 1000))
    ys = rng.normal(size=(1000, 20))
    assert np.allclose(cubic_spline(xs, ys)(xs[:-1] + 0.01), CubicSpline(xs, ys, bc_type="natural")(xs[:-1] + 0.01),
                       rtol=1e-10, atol=1e-10)
    rows.append(("(c) build natural spline, 20 x 1,000 keys",
                 *best_pair(lambda: cubic_spline(xs, ys, "natural"),
                            lambda: CubicSpline(xs, ys, bc_type="natural"), 10, R)))

    xl = np.cumsum(rng.uniform(0.05, 0.5, 100_000))
    ts = np.sort(rng.uniform(xl[0], xl[-1], 1_000_000))
    tu = rng.permutation(ts)
    long_rows = []
    for joints in (1, 6):
        yl, ml = rng.normal(size=(xl.size, joints)), rng.normal(size=(xl.size, joints))
        ours, ref = cubic_hermite(xl, yl, ml), CubicHermiteSpline(xl, yl, ml)
        assert np.allclose(ours(ts), ref(ts), rtol=1e-12, atol=1e-12)
        rows.append((f"(d) long track, 10^6 sorted times x {joints}",
                     *best_pair(lambda: ours(ts), lambda: ref(ts), 1, R)))
        long_rows.append((f"(e) long track, 10^6 shuffled times x {joints}",
                          *best_pair(lambda: ours(tu), lambda: ref(tu), 1, R)))

    print(f"{machine()} | scipy {scipy.__version__}")
    print(f"best of {R} batches (ours and scipy's alternating, one process)\n")
    print(f"{'case':<44}{'ours (us)':>12}{'scipy (us)':>12}{'ratio':>8}  target")
    for name, a, b in rows:
        r = a / b
        print(f"{name:<44}{a * 1e6:>12.2f}{b * 1e6:>12.2f}{r:>8.2f}  <= 1.0 {'ok' if r <= 1.0 else 'MISSED'}")
    for name, a, b in long_rows:
        print(f"{name:<44}{a * 1e6:>12.2f}{b * 1e6:>12.2f}{a / b:>8.2f}  (reported)")


if __name__ == "__main__":
    main()
