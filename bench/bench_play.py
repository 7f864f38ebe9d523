"""Whole-process ``servotween play --fast`` of a 60 s animation against a bare MuJoCo process.

Both are timed as a user meets them: a new Python process from start to exit (imports, loading the model,
``play``'s start check, the lock-step run, the summary), with Python's bytecode cache as a user has it. The
bare process imports only mujoco and numpy, loads the same bundled arm model and makes the same ``mj_step``
calls (one control period of physics per tick, as many ticks as ``play`` ran, ``ctrl`` set every tick from
setpoints baked beforehand). The runs alternate, and the figures are the best of ``--repeat`` (a shared
machine's noise only ever adds time), with the median of the paired ratios beside. Target: play / bare ≤ 1.5
with lag compensation on (``play``'s default).

Usage: python bench/bench_play.py [--repeat 7] [--no-lead]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import machine, print_rows

RATE = 100.0
DURATION = 60.0
BARE = """\
import sys
import mujoco
import numpy as np

model = mujoco.MjModel.from_xml_path(sys.argv[1])
data = mujoco.MjData(model)
mujoco.mj_resetDataKeyframe(model, data, 0)
setpoints = np.load(sys.argv[2])
ticks, steps = int(sys.argv[3]), int(sys.argv[4])
for k in range(ticks):
    data.ctrl[:] = setpoints[min(k, len(setpoints) - 1)]
    mujoco.mj_step(model, data, nstep=steps)
print(f"{data.time:.3f}")
"""


def animation() -> str:
    """A 60 s PCHIP animation of all six joints within the bundled arm's limits: a pose every 2 s."""
    rng = np.random.default_rng(60)
    span = {"base": (-60, 60), "shoulder": (-35, 35), "elbow": (-70, 70), "wrist_pitch": (-45, 45),
            "wrist_roll": (-90, 90), "gripper": (0, 40)}
    lines = ["name: bench60", "interpolation: pchip", "keyframes:"]
    for i, t in enumerate(np.arange(0.0, DURATION + 1e-9, 2.0)):
        pose = {j: (0.0 if i in (0, DURATION / 2) else round(float(rng.uniform(*s)), 1)) for j, s in span.items()}
        if t == DURATION:
            pose = {j: 0.0 for j in span}
        body = ", ".join(f"{j}: {v:g}" for j, v in pose.items())
        lines.append(f"  - {{t: {t:g}, pose: {{{body}}}}}")
    return "\n".join(lines) + "\n"


def timed(cmd: list[str], env: dict[str, str]) -> tuple[float, str]:
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr}")
    return wall, proc.stdout


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--no-lead", action="store_true", help="play without the lag compensation")
    args = p.parse_args(argv)
    from servotween.sim.mjcf import resolve_model

    tmp = Path(tempfile.mkdtemp(prefix="servotween-bench-"))
    anim = tmp / "bench60.yaml"
    anim.write_text(animation())
    bare = tmp / "bare.py"
    bare.write_text(BARE)
    # Both processes as a user's Python runs them: with its bytecode cache (a sandbox may export
    # PYTHONDONTWRITEBYTECODE, which makes every run compile servotween's sources again), no MUJOCO_GL.
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM",
                                                            "PYTHONDONTWRITEBYTECODE")}
    play = [sys.executable, "-m", "servotween.controller.cli", "play", str(anim), "--fast"]
    play += ["--no-lead"] if args.no_lead else []
    _, out = timed(play, env)                # the ticks play runs; a warm file cache and bytecode cache
    ticks = int(re.search(r"ticks: (\d+) at", out).group(1))
    baked = subprocess.run([sys.executable, "-m", "servotween.controller.cli", "bake", str(anim), "--rate",
                            str(RATE)], capture_output=True, text=True, check=True, env=env).stdout
    rows = np.loadtxt(baked.splitlines()[1:], delimiter=",")
    np.save(tmp / "setpoints.npy", np.radians(rows[:, 1:]))
    steps = round(1.0 / RATE / 0.001)                        # the bundled arm's 1 ms timestep
    bare_cmd = [sys.executable, str(bare), str(resolve_model("builtin")), str(tmp / "setpoints.npy"), str(ticks),
                str(steps)]
    ours, theirs = [], []
    for _ in range(args.repeat):
        ours.append(timed(play, env)[0])
        theirs.append(timed(bare_cmd, env)[0])
    best, ref = min(ours), min(theirs)
    paired = statistics.median(o / r for o, r in zip(ours, theirs))
    print(f"whole-process play --fast, bundled arm, {RATE:g} Hz, {DURATION:g} s animation ({ticks} ticks, "
          f"{ticks * steps} mj_step){', no lead' if args.no_lead else ', with lag compensation'}; "
          f"best of {args.repeat} alternating runs; load {os.getloadavg()[0]:.1f}")
    print(machine())
    print_rows([("servotween play --fast", f"{best:.3f} s", ""),
                ("bare MuJoCo process, same steps", f"{ref:.3f} s", ""),
                ("ratio (best / best)", f"{best / ref:.2f}", "target <= 1.5"),
                ("ratio (median of the pairs)", f"{paired:.2f}", "")])
    return 0


if __name__ == "__main__":
    sys.exit(main())
