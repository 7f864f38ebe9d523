"""Lock-step playback speed: a 10 s animation at 100 Hz on the bundled simulated arm.

Compares, in one run (``--repeat`` pairs of runs, each servotween run followed by a bare run; the figures are
best-of-N, since a shared machine's noise only ever adds time, with the median of the paired ratios beside):

- servotween's whole loop (Player → SafetyFilter → lag compensation → MujocoBackend, lock-step clock, no
  telemetry; as ``play --fast`` runs it, ``--no-lead`` without the lag compensation) against the animation's
  own duration: target ≥ 20× real time;
- against a bare MuJoCo loop on the same model doing the same ``mj_step`` calls, with ``ctrl`` set every
  tick from precomputed setpoints: target ≤ 1.5× its wall time.

``--cpu`` times both loops in this thread's CPU time instead of wall time, for a machine other jobs load.

Usage: python bench/bench_lockstep.py [--repeat 21] [--telemetry] [--no-lead] [--cpu]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from servotween.controller.document.animation import load_animation
from servotween.controller.document.bundled import DEFAULT_ROBOT, bundled_path
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import load_robot_config
from servotween.controller.session.robot import joint_limits, lead_twin, make_lead
from servotween.controller.terms import DEG
from servotween.controller.engine.player import Player
from servotween.controller.engine.runner import LoopSettings, Pipeline, run
from servotween.controller.engine.safety import SafetyFilter
from servotween.controller.engine.telemetry import TelemetryWriter
from servotween.sim.backend import MujocoBackend
from servotween.sim.mjcf import load_model
from _common import print_rows

RATE = 100.0
CLOCK = time.perf_counter   # --cpu: time.thread_time (this thread's CPU time: what other jobs take is left out)
ANIMATION = """\
name: bench10
interpolation: pchip
keyframes:
  - {t: 0,  pose: {base: 0, shoulder: 0, elbow: 0, wrist_pitch: 0, wrist_roll: 0, gripper: 0}}
  - {t: 2,  pose: {base: 60, shoulder: 30, elbow: -60, wrist_pitch: 30, wrist_roll: 90, gripper: 40}}
  - {t: 4,  pose: {base: -60, shoulder: 10, elbow: -90, wrist_pitch: 45, wrist_roll: -90, gripper: 0}}
  - {t: 6,  pose: {base: 30, shoulder: 40, elbow: -30, wrist_pitch: -20, wrist_roll: 0, gripper: 30}}
  - {t: 8,  pose: {base: -20, shoulder: -20, elbow: 40, wrist_pitch: 20, wrist_roll: 45, gripper: 10}}
  - {t: 10, pose: {base: 0, shoulder: 0, elbow: 0, wrist_pitch: 0, wrist_roll: 0, gripper: 0}}
"""


def servotween_run(motion, config, telemetry_dir: str | None, led: bool = True):
    backend = MujocoBackend(config.sim.model, joints=[(j.name, j.mujoco) for j in config.joints],
                            realtime=False)
    backend.open()
    specs = list(backend.joints)
    state = backend.read_state()
    bound = motion.bind([s.name for s in specs], [DEG] * len(specs), state.position)
    limits = joint_limits(config, specs)
    player = Player(bound, limits, loops=1, speed=1.0)
    start = player.start
    planning = []

    def timed_start(measured):
        t = CLOCK()
        start(measured)
        planning.append(CLOCK() - t)

    player.start = timed_start
    safety = SafetyFilter(limits, state.position, min_dt=1 / RATE)
    lead = make_lead(config, specs, limits, RATE, twin=lead_twin(config))[0] if led else None
    telemetry = None
    if telemetry_dir is not None:
        telemetry = TelemetryWriter(open(Path(telemetry_dir) / "t.csv", "wb", buffering=0), specs, config.units)
    wall = CLOCK()
    stats = run(backend, Pipeline(player, safety, lead), LoopSettings(RATE, expected_ticks=int(RATE * 12)),
                telemetry=telemetry)
    wall = CLOCK() - wall
    steps = round(backend.data.time / backend.model.opt.timestep)
    backend.close()
    return wall, stats, steps, planning[0]


def bare_run(setpoints: np.ndarray, steps_per_tick: int, ticks: int) -> float:
    model, _ = load_model("builtin")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    wall = CLOCK()
    for k in range(ticks):
        data.ctrl[:] = setpoints[k % len(setpoints)]
        mujoco.mj_step(model, data, nstep=steps_per_tick)
    return CLOCK() - wall


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=21)
    p.add_argument("--telemetry", action="store_true", help="also write telemetry (to a temp dir)")
    p.add_argument("--no-lead", action="store_true", help="without the lag compensation")
    p.add_argument("--cpu", action="store_true", help="time in this thread's CPU time, not wall time")
    args = p.parse_args(argv)
    global CLOCK
    CLOCK = time.thread_time if args.cpu else time.perf_counter

    tmp = tempfile.mkdtemp(prefix="servotween-bench-")
    anim_path = os.path.join(tmp, "bench10.yaml")
    Path(anim_path).write_text(ANIMATION)
    motion = compile_animation(load_animation(anim_path))
    config = load_robot_config(bundled_path(DEFAULT_ROBOT))
    ours, bare, plans = [], [], []
    for _ in range(args.repeat):
        wall, stats, steps, plan = servotween_run(motion, config, tmp if args.telemetry else None,
                                                  led=not args.no_lead)
        ours.append(wall)
        plans.append(plan)
        steps_per_tick = round(steps / stats.ticks)
        t = np.arange(stats.ticks) / RATE
        setpoints = motion.sample(np.clip(t, *motion.span)) * DEG
        bare.append(bare_run(setpoints, steps_per_tick, stats.ticks))
    best = min(range(args.repeat), key=lambda i: ours[i])
    w, b, plan = ours[best], min(bare), plans[best]
    paired = statistics.median(o / r for o, r in zip(ours, bare))
    sim_time = stats.duration
    print(f"lock-step playback, bundled arm, {RATE:g} Hz, {motion.duration:g} s animation "
          f"({stats.ticks} ticks incl. blend/settle, {steps} mj_step, {sim_time:.2f} s simulated)"
          f"{', with telemetry' if args.telemetry else ''}{', no lead' if args.no_lead else ', with lead'}"
          f"{', CPU time' if args.cpu else ''}; "
          f"best of {args.repeat}")
    rows = [
        ("servotween loop wall time", f"{w * 1e3:8.1f} ms", ""),
        ("  of which Player.start (blend-in planning)", f"{plan * 1e3:8.1f} ms", ""),
        ("bare MuJoCo loop wall time", f"{b * 1e3:8.1f} ms", ""),
        ("per tick: servotween / bare", f"{w / stats.ticks * 1e6:6.1f} / {b / stats.ticks * 1e6:.1f} µs", ""),
        ("real-time factor (simulated s / wall s)", f"{sim_time / w:8.1f} ×", "target ≥ 20"),
        ("overhead vs bare MuJoCo", f"{w / b:8.2f} ×", "target ≤ 1.5"),
        ("  median of the paired ratios", f"{paired:8.2f} ×", ""),
        ("  ticks only (without the planning)", f"{(w - plan) / b:8.2f} ×", ""),
    ]
    print_rows(rows, 20)
    ok = sim_time / w >= 20 and w / b <= 1.5
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
