"""Cost of bare MuJoCo physics on the bundled models: µs per mj_step, Python loop vs ``nstep``; and the
lateness of the real-time clock.

The reference for servotween's own overhead: the engine's lock-step tick at rate R costs at least
``1 / (R · timestep)`` of these steps. Run: ``python bench/bench_sim_step.py [--seconds S]``.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from servotween.sim.backend import MujocoBackend
from servotween.sim.mjcf import load_model


def per_step_us(run, steps: int, repeats: int) -> float:
    """Best of ``repeats`` runs of ``run(steps)``, in µs per step."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        run(steps)
        best = min(best, time.perf_counter() - start)
    return best / steps * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--realtime-seconds", type=float, default=2.0, help="wall seconds of real-time ticks")
    args = parser.parse_args()

    print(f"mujoco {mujoco.__version__}; best of {args.repeats} runs of {args.seconds:g} s simulated, moving goals")
    print(f"{'model':<13} {'timestep':>9} {'variant':<44} {'us/step':>8} {'x realtime':>11}")
    for spec in ("builtin:arm", "builtin:head"):
        model, _ = load_model(spec)
        data = mujoco.MjData(model)
        dt = model.opt.timestep
        steps = round(args.seconds / dt)
        rng = np.random.default_rng(0)
        lo, hi = model.actuator_ctrlrange.T

        def python_loop(n: int) -> None:
            mujoco.mj_resetData(model, data)
            data.ctrl[:] = rng.uniform(lo, hi)
            for _ in range(n):
                mujoco.mj_step(model, data)

        def nstep(n: int) -> None:
            mujoco.mj_resetData(model, data)
            data.ctrl[:] = rng.uniform(lo, hi)
            mujoco.mj_step(model, data, nstep=n)

        backend = MujocoBackend(spec)
        rate = 100.0
        goals = rng.uniform(lo, hi)

        def lockstep_ticks(n: int) -> None:
            start = round(backend.clock.now() * rate)
            for k in range(start + 1, start + round(n * dt * rate) + 1):
                backend.read_state()
                backend.write_goals(goals)
                backend.clock.sleep_until(k / rate)

        for name, run in (("mj_step, Python loop", python_loop), ("mj_step(nstep=N)", nstep),
                          (f"backend ticks at {rate:g} Hz (read+write+clock)", lockstep_ticks)):
            us = per_step_us(run, steps, args.repeats)
            print(f"{spec:<13} {dt * 1e3:>7.1f}ms {name:<44} {us:>8.2f} {dt / (us * 1e-6):>10.0f}x")

    print()
    print(f"RealtimeClock on builtin:arm, {args.realtime_seconds:g} s of wall time (lateness = wake - deadline)")
    print(f"{'rate':>6} {'ticks':>6} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8}")
    for rate in (100.0, 500.0):
        backend = MujocoBackend("builtin", realtime=True)
        backend.open()
        late = []
        for k in range(1, round(args.realtime_seconds * rate) + 1):
            backend.read_state()
            backend.clock.sleep_until(k / rate)
            late.append(backend.clock.now() - k / rate)
        late_ms = np.array(late) * 1e3
        print(f"{rate:>5g}Hz {len(late):>6} {np.percentile(late_ms, 50):>8.3f} {np.percentile(late_ms, 99):>8.3f} "
              f"{late_ms.max():>8.3f}")
        backend.close()


if __name__ == "__main__":
    main()
