"""Speed of servotween.interp rotations against scipy.spatial.transform, side by side.

Run:  python bench/bench_interp_rotations.py [--repeats N]

Cases (per call; the playback tick evaluates one time, the baker and the checker whole arrays):
  RotationCurve(t) slerp vs scipy Slerp(t), 50 keys, for 1 and 10,000 times; squad and the analytic
  angular velocity at 10,000 times; Euler conversion "ZYX" of 10,000 quaternions both ways.
Each timing is the median over repetitions (time.perf_counter) of a batch of calls.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from servotween.interp.euler import euler_from_quat, quat_from_euler
from servotween.interp.quaternion import quat_normalize
from servotween.interp.rotation_curve import RotationCurve
from _common import median_time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.uniform(0.1, 1.0, 50))
    q = quat_normalize(rng.normal(size=(50, 4)))
    t = np.sort(rng.uniform(x[0], x[-1], 10_000))
    slerp, squad = RotationCurve(x, q), RotationCurve(x, q, "squad")
    ref = Slerp(x, Rotation.from_quat(q, scalar_first=True))
    angles = rng.uniform(-np.pi, np.pi, (10_000, 3))
    quats = quat_normalize(rng.normal(size=(10_000, 4)))
    rows = [
        ("slerp curve, 1 time", lambda: slerp(t[5]), lambda: ref(t[5])),
        ("slerp curve, 10k times", lambda: slerp(t), lambda: ref(t)),
        ("squad curve, 10k times", lambda: squad(t), None),
        ("squad angular velocity, 10k", lambda: squad.angular_velocity(t), None),
        ("quat_from_euler ZYX, 10k", lambda: quat_from_euler(angles, "ZYX"),
         lambda: Rotation.from_euler("ZYX", angles)),
        ("euler_from_quat ZYX, 10k", lambda: euler_from_quat(quats, "ZYX"),
         lambda: Rotation.from_quat(quats, scalar_first=True).as_euler("ZYX")),
        ("curve.euler ZYX (unwrapped), 10k", lambda: slerp.euler(t, "ZYX"), None),
    ]
    print(f"{'case':36s} {'ours (µs)':>12s} {'scipy (µs)':>12s} {'ratio':>7s}")
    for name, ours, theirs in rows:
        number = 2000 if "1 time" in name else 20
        a = median_time(ours, number, args.repeats) * 1e6
        b = median_time(theirs, number, args.repeats) * 1e6 if theirs else float("nan")
        print(f"{name:36s} {a:12.1f} {b:12.1f} {a / b:7.2f}")


if __name__ == "__main__":
    main()
