"""Per-tick cost of the playback logic: Player.step + SafetyFilter.apply + Lead.step on 6 joints.

Run:  python bench/bench_tick.py [--ticks N]

A realistic animation: 10 keys on 6 joints (Catmull-Rom cubic Hermite, degree units converted to
radians), looping forever at 100 Hz with a pause/resume and a speed change along the way, so ramps,
loop joins and steady playback are all in the sample. Reports the median and 99th percentile of each
stage (time.perf_counter around each call) and of the whole tick; target: median tick <= 50 µs.
The lag compensation (Lead.step: the bundled arm's model responses, its gravity term from the MJCF twin,
the final clamp) is part of the tick. The telemetry row (TelemetryWriter.write, buffered in memory: no
flush during the run) is timed separately and added to a second total.
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from servotween.controller.engine.backend import JointSpec
from servotween.controller.engine.limits import JointLimits
from servotween.controller.document.motion import Motion
from servotween.controller.engine.player import Player
from servotween.controller.engine.safety import SafetyFilter
from servotween.controller.engine.lead import Lead
from servotween.controller.session.robot import model_responses
from servotween.sim.twin import Twin
from servotween.interp import cubic_hermite
from _common import cpu_model

JOINTS = ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper"]
DEG = np.pi / 180


def animation() -> Motion:
    """10 keys over 9 s on 6 joints, in degrees, Catmull-Rom slopes (zero at the ends)."""
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 9.0, 10)
    y = rng.uniform(-60, 60, (10, 6))
    m = np.zeros_like(y)
    m[1:-1] = (y[2:] - y[:-2]) / (t[2:] - t[:-2])[:, None]
    return Motion(JOINTS, "deg", cubic_hermite(t, y, m), list(range(6)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=20000)
    args = ap.parse_args()

    motion = animation().bind(JOINTS, np.full(6, DEG), np.zeros(6))
    limits = JointLimits.build([-150 * DEG] * 6, [150 * DEG] * 6, [180 * DEG] * 6, [900 * DEG] * 6)
    start = np.full(6, 0.3)
    player = Player(motion, limits, loops=0)
    player.start(start)
    safety = SafetyFilter(limits, start, names=JOINTS, min_dt=0.01)
    twin = Twin("builtin:arm", [(j, j) for j in JOINTS])
    lead = Lead(model_responses(twin), 0.01, limits, twin.holding_effort)
    lead.reset(start)
    with tempfile.TemporaryDirectory() as tmp:
        try:
            from servotween.controller.engine.telemetry import TelemetryWriter
            telemetry = TelemetryWriter(open(Path(tmp) / "t.csv", "wb", buffering=0),
                                        [JointSpec(j) for j in JOINTS], "deg",
                                        flush_every=1e12)
        except ImportError:
            telemetry = None
        pc = time.perf_counter
        n = args.ticks
        t_motion, t_step, t_apply, t_lead, t_tel = (np.empty(n) for _ in range(5))
        meas = start.copy()
        dt = 0.01
        for k in range(n):
            if k % 3000 == 1000:
                player.pause()
            elif k % 3000 == 1200:
                player.resume()
            elif k % 3000 == 2000:
                player.set_speed(1.5 if player.target_speed == 1.0 else 1.0)
            a = pc()
            desired = player.step(dt)
            b = pc()
            target = safety.apply(desired, dt)
            c = pc()
            cmd = lead.step(target, dt)
            c2 = pc()
            if telemetry is not None:
                telemetry.write(k * dt, 0.0, lead.target, cmd, meas)
            d = pc()
            motion.position(1.234 + (k % 700) * 0.01, meas)   # the motion evaluation alone, for scale
            e = pc()
            t_step[k], t_apply[k], t_lead[k], t_tel[k], t_motion[k] = b - a, c - b, c2 - c, d - c2, e - d
            meas = cmd
        if telemetry is not None:
            telemetry.close()

    us = 1e6
    tick = t_step + t_apply + t_lead
    rows = [("motion.position (part of step)", t_motion), ("Player.step", t_step),
            ("SafetyFilter.apply", t_apply), ("Lead.step", t_lead), ("step + apply + lead", tick)]
    if telemetry is not None:
        rows += [("TelemetryWriter.write (memory)", t_tel), ("step + apply + lead + telemetry", tick + t_tel)]
    print(f"per-tick cost, 6 joints, 10-key animation, {n} ticks ({cpu_model()}, Python "
          f"{platform.python_version()}, numpy {np.__version__})")
    print(f"{'stage':34s} {'median µs':>10s} {'p99 µs':>10s}")
    for name, arr in rows:
        print(f"{name:34s} {np.median(arr) * us:10.2f} {np.percentile(arr, 99) * us:10.2f}")
    if telemetry is None:
        print("(controller/telemetry.py not available: no telemetry row)")
    total = np.median(tick)
    print(f"target: median step + apply + lead <= 50 µs: {'met' if total * us <= 50 else 'NOT met'}")
    print(f"loops played: {player.loop}, events: {len(safety.events)}, lead clamp events: {len(lead.clamp.events)}")


if __name__ == "__main__":
    main()
