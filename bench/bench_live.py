"""What a live-tuning reload costs the control loop: tick lateness around each reload against the same run's
quiet stretches.

``servotween play`` runs in its own process, in real time, with ``--telemetry``, on the bundled simulated arm
and on the Dynamixel emulator (its own process, 6 XM430-W350 on the arm's physics, every byte paced at 1 Mbps,
reached over ``socket://``). While it plays, this script saves edits to the watched files every ``--every``
seconds (3): the animation (a keyframe value), the elbow's gains, and on the emulated servos the elbow's
offset. Each save is loaded, parsed and checked by play's watching thread. Per case, the table compares the
ticks in the window after each save (``--window`` s, 1.5: the watch's debounce, the load, the check and the
change's application all fall in it) with those in the same length of time just before it, when no reload
runs: lateness p50 / p99 / max and late ticks (later than a fifth of a period or skipped); on the servos also
the stale readings (a reply that did not come). Target: the reload windows' max lateness about that of the
quiet windows (a tick delayed by no more than about a millisecond).

The windows are placed from the time play prints ``playing …`` (a few ms before its first tick).

Usage: python bench/bench_live.py [--rate 200] [--edits 4] [--every 3] [--window 1.5] [--only sim|dxl]
"""

from __future__ import annotations

import argparse
import csv
import math
import queue
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from servotween.controller.document.bundled import DEFAULT_ROBOT, bundled_path
from servotween.sim.emulator import ServoSpec, spawn
from _common import machine, print_rows

ARM = ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper"]
CENTRE = {"gripper": 25.0}
"""Where each joint's wave is centred (deg; 0 for the others): inside the arm's limits."""


def animation_text(base_peak: float) -> str:
    """A 4 s wave over every joint (±15° pchip, phase-shifted joint by joint), the base peaking at
    ``base_peak`` at its second key; starts and ends at rest."""
    lines = ["name: wave", "interpolation: pchip", "keyframes:"]
    for k in range(9):
        pose = {j: CENTRE.get(j, 0.0) + 15.0 * math.sin(math.pi * (k / 4 + i / len(ARM))) for i, j in
                enumerate(ARM)}
        if k == 1:
            pose["base"] = base_peak
        if k in (0, 8):
            pose = {j: CENTRE.get(j, 0.0) + 15.0 * math.sin(math.pi * i / len(ARM)) for i, j in enumerate(ARM)}
        lines += [f"  - t: {k * 0.5}", "    pose: {" + ", ".join(f"{j}: {v:.2f}" for j, v in pose.items()) + "}"]
    return "\n".join(lines) + "\n"


@dataclass
class Case:
    name: str
    dxl: bool
    edit: str                    # "animation", "gains" or "offset"
    saves: list[float] = field(default_factory=list)    # seconds after "playing" each edit was saved
    applied: int = 0


class Lines:
    """A stream's lines with their arrival time (perf_counter), read in a thread."""

    def __init__(self, stream):
        self.q: queue.Queue[tuple[float, str]] = queue.Queue()
        self.all: list[str] = []
        threading.Thread(target=self._read, args=(stream,), daemon=True).start()

    def _read(self, stream):
        for line in stream:
            self.q.put((time.perf_counter(), line.rstrip("\n")))

    def wait_for(self, text: str, timeout: float) -> float:
        end = time.perf_counter() + timeout
        while time.perf_counter() < end:
            try:
                at, line = self.q.get(timeout=0.1)
            except queue.Empty:
                continue
            self.all.append(line)
            if text in line:
                return at
        raise RuntimeError(f"no line with {text!r} in {timeout} s: {self.all}")

    def rest(self) -> list[str]:
        while True:
            try:
                self.all.append(self.q.get_nowait()[1])
            except queue.Empty:
                return self.all


def robot_config(directory: Path, port: str | None, rate: float) -> Path:
    doc = yaml.safe_load(Path(bundled_path(DEFAULT_ROBOT)).read_text())
    doc["rate_hz"] = rate
    doc["joints"]["elbow"]["offset"] = 0
    if port is not None:
        doc["backend"] = "dynamixel"
        doc["dynamixel"].update(port=port, latency_ms=0)
    path = directory / "robot.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def edit(case: Case, k: int, robot: Path, anim: Path) -> None:
    """Save the k-th edit of ``case`` (each differs from the one before)."""
    if case.edit == "animation":
        anim.write_text(animation_text(30.0 + 2.0 * ((k % 2) + 1)))
        return
    doc = yaml.safe_load(robot.read_text())
    elbow = doc["joints"]["elbow"]
    if case.edit == "gains":
        elbow["gains"] = {"p": 900 + 100 * (k % 2)}
    else:
        elbow["offset"] = 2 * ((k + 1) % 2)
    robot.write_text(yaml.safe_dump(doc, sort_keys=False))


def play(case: Case, args, directory: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """One run of the case: (tick times s, lateness ms, stale reading per tick, play's output lines)."""
    emulator = None
    if case.dxl:
        emulator = spawn([ServoSpec(i + 1, "XM430-W350", j) for i, j in enumerate(ARM)], "--wire-time", "--tcp",
                         "0")
    try:
        robot = robot_config(directory, emulator.url if emulator else None, args.rate)
        anim = directory / "wave.yaml"
        anim.write_text(animation_text(30.0))
        out = directory / "t.csv"
        proc = subprocess.Popen([sys.executable, "-m", "servotween.controller.cli", "play", str(anim), "--robot",
                                 str(robot), "--loop", "0", "--telemetry", str(out), "--force"],
                                stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        stdout, stderr = Lines(proc.stdout), Lines(proc.stderr)
        try:
            start = stdout.wait_for("playing", timeout=60)
            for k in range(args.edits):
                at = start + args.every * (k + 1)
                time.sleep(max(0.0, at - time.perf_counter()))
                edit(case, k, robot, anim)
                case.saves.append(time.perf_counter() - start)
            time.sleep(max(0.0, start + args.every * (args.edits + 1) - time.perf_counter()))
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        lines = stdout.rest() + stderr.rest()
        if proc.returncode != 130:
            raise RuntimeError(f"{case.name}: play exited {proc.returncode}: {lines}")
    finally:
        if emulator is not None:
            emulator.stop()
    with open(out, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    t = np.array([float(r[0]) for r in body])
    late = np.array([float(r[1]) for r in body])
    faults = header.index("faults")
    stale = np.array(["stale" in r[faults] for r in body])
    case.applied = sum(" -> " in line for line in lines if not line.startswith("servotween:"))
    return t, late, stale, lines


def windows(t: np.ndarray, saves: list[float], width: float) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the ticks in the reload windows [save, save + width) and in the quiet ones [save - width, save)."""
    reload = np.zeros(t.shape, bool)
    quiet = np.zeros(t.shape, bool)
    for s in saves:
        reload |= (t >= s) & (t < s + width)
        quiet |= (t >= s - width) & (t < s)
    return reload, quiet


def describe(late: np.ndarray, stale: np.ndarray, tolerance_ms: float, dxl: bool) -> str:
    if not late.size:
        return "no ticks"
    p50, p99, top = np.percentile(late, [50, 99, 100])
    text = f"{p50:6.3f} / {p99:6.3f} / {top:7.3f} ms, {int(np.sum(late > tolerance_ms)):3d} late"
    return text + (f", {int(stale.sum())} stale" if dxl else "")


CASES = [Case("sim: animation edit", False, "animation"), Case("sim: gains edit", False, "gains"),
         Case("dynamixel: offset edit", True, "offset"), Case("dynamixel: gains edit", True, "gains"),
         Case("dynamixel: animation edit", True, "animation")]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rate", type=float, default=200.0, help="control rate in Hz (default 200)")
    p.add_argument("--edits", type=int, default=4, help="edits per case (default 4)")
    p.add_argument("--every", type=float, default=3.0, help="seconds between edits (default 3)")
    p.add_argument("--window", type=float, default=1.5, help="window after (and before) each save, s (1.5)")
    p.add_argument("--only", choices=["sim", "dxl"], help="only the simulated arm's or the servos' cases")
    args = p.parse_args(argv)
    if args.window > args.every / 2:
        p.error("--window must be at most half of --every (the windows must not overlap)")
    cases = [c for c in CASES if args.only is None or c.dxl == (args.only == "dxl")]
    tolerance = 1e3 / args.rate / 5
    print(machine())
    print(f"live reloads during a real-time play at {args.rate:g} Hz: {args.edits} saves per case, one every "
          f"{args.every:g} s; ticks within {args.window:g} s after a save against those within {args.window:g} s "
          f"before it (lateness p50 / p99 / max, ticks later than {tolerance:.2f} ms)")
    rows = []
    worst_reload = worst_quiet = 0.0
    for case in cases:
        with tempfile.TemporaryDirectory() as d:
            t, late, stale, lines = play(case, args, Path(d))
        reload, quiet = windows(t, case.saves, args.window)
        rows.append((case.name, "", f"{case.applied} of {args.edits} edits applied"))
        rows.append(("  after a save (reload)", describe(late[reload], stale[reload], tolerance, case.dxl), ""))
        rows.append(("  before a save (quiet)", describe(late[quiet], stale[quiet], tolerance, case.dxl), ""))
        if case.applied < args.edits:
            rows.append(("  play said", "; ".join(x for x in lines if "servotween:" in x)[:200], ""))
        worst_reload = max(worst_reload, float(late[reload].max(initial=0)))
        worst_quiet = max(worst_quiet, float(late[quiet].max(initial=0)))
    print_rows(rows, 44)
    print(f"worst tick: {worst_reload:.3f} ms after a save, {worst_quiet:.3f} ms before one "
          f"(ratio {worst_reload / max(worst_quiet, 1e-9):.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
