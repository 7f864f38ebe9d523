"""Real-time playback timing: the demo, looped, at 200 Hz on the simulated arm for 60 s.

Reports tick lateness (p50 / p99 / max), late ticks (later than a fifth of a period, or skipped) and
drift: the last tick's time against its ideal time on the absolute deadline grid, and the simulated time
against the wall clock at the end. Targets: p99 ≤ 1 ms, late ticks ≤ 0.5 %.

Usage: python bench/bench_realtime.py [--seconds 60] [--rate 200] [--telemetry]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from servotween.controller.document.animation import load_animation
from servotween.controller.document.bundled import DEFAULT_ROBOT, DEMO_ANIMATION, bundled_path
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import load_robot_config
from servotween.controller.session.robot import joint_limits
from servotween.controller.terms import DEG
from servotween.controller.engine.player import Player
from servotween.controller.engine.runner import LoopSettings, Pipeline, StopFlag, run
from servotween.controller.engine.safety import SafetyFilter
from servotween.controller.engine.telemetry import TelemetryWriter
from servotween.sim.backend import MujocoBackend
from _common import print_rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=60.0, help="how long to play (default 60)")
    p.add_argument("--rate", type=float, default=200.0, help="control rate in Hz (default 200)")
    p.add_argument("--telemetry", action="store_true", help="also write telemetry (to a temp dir)")
    p.add_argument("--spin-ms", type=float, help="override the real-time clock's busy-wait margin (ms)")
    args = p.parse_args(argv)

    motion = compile_animation(load_animation(bundled_path(DEMO_ANIMATION)))
    config = load_robot_config(bundled_path(DEFAULT_ROBOT))
    backend = MujocoBackend(config.sim.model, joints=[(j.name, j.mujoco) for j in config.joints],
                            realtime=True)
    if args.spin_ms is not None:
        backend.clock._spin = args.spin_ms * 1e-3
    backend.open()
    specs = list(backend.joints)
    state = backend.read_state()
    bound = motion.bind([s.name for s in specs], [DEG] * len(specs), state.position)
    limits = joint_limits(config, specs)
    player = Player(bound, limits, loops=0, speed=1.0)       # loop until stopped
    safety = SafetyFilter(limits, state.position)
    telemetry = None
    if args.telemetry:
        telemetry = TelemetryWriter(open(Path(tempfile.mkdtemp()) / "t.csv", "wb", buffering=0), specs, config.units)
    flag = StopFlag()

    def on_tick(stats):
        if stats.duration >= args.seconds:
            flag.request()

    wall = time.perf_counter()
    settings = LoopSettings(args.rate, expected_ticks=int(args.rate * (args.seconds + 5)))
    stats = run(backend, Pipeline(player, safety), settings, stop=flag, telemetry=telemetry, on_tick=on_tick)
    wall = time.perf_counter() - wall
    sim_lag = backend.clock.now() - float(backend.data.time)
    backend.close()

    period = 1.0 / args.rate
    ideal_last = (stats.ticks + stats.skipped) * period
    drift = stats.duration - ideal_last
    late_pct = 100 * stats.late_fraction
    p99 = stats.lateness_percentile(99)
    print(f"real-time playback, bundled arm, demo looped, {args.rate:g} Hz, {stats.duration:.1f} s "
          f"({wall:.1f} s wall){', with telemetry' if args.telemetry else ''}")
    rows = [
        ("ticks run / skipped", f"{stats.ticks} / {stats.skipped}", ""),
        ("lateness p50", f"{stats.lateness_percentile(50):.3f} ms", ""),
        ("lateness p99", f"{p99:.3f} ms", "target ≤ 1 ms"),
        ("lateness max", f"{stats.lateness_percentile(100):.3f} ms", ""),
        ("late ticks", f"{stats.late_ticks} ({late_pct:.3f} %)", "target ≤ 0.5 %"),
        ("drift: last tick vs its ideal time", f"{drift * 1e3:+.3f} ms", ""),
        ("wall clock ahead of simulated time at end", f"{sim_lag * 1e3:+.3f} ms", ""),
    ]
    print_rows(rows, 22)
    return 0 if p99 <= 1.0 and late_pct <= 0.5 else 1


if __name__ == "__main__":
    sys.exit(main())
