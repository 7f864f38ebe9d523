"""Dynamixel control rate against the emulator in its own process, every byte paced at the bus's baud rate.

Three measurements, each against the wire limit (the bytes of one Sync Write + one (Fast) Sync Read at 10 bits
per byte, Return Delay 0):

(a) the control loop (engine + backend, ``controller.engine.runner.run``) at 80 % of the wire limit with
    6 X-series servos at 1 Mbps, Fast Sync Read and Sync Read, for ``--seconds`` (30): lateness p50/p99/max,
    late ticks, stale readings. Target: p99 lateness <= 1 ms. Beside it, what a bare dynamixel-sdk loop
    sustains unpaced against the same emulator (the ceiling of this host, transport and emulator).
(b) host time per cycle of the whole tick (Player.step, SafetyFilter.apply, read_state, write_goals, the
    statistics) against a bare dynamixel-sdk loop doing the same Sync Write + Fast Sync Read (GroupSyncWrite,
    GroupSyncRead, getData) on the same port, unpaced, in alternating batches; the backend is set up for the
    rate of (a) (its low-rate health reads go where that rate's period leaves time). Target: <= 1.3x.
(c) the highest rate for 6, 12 and 20 servos at 1 and 4 Mbps: cycles per second of the unpaced tick and of
    the bare dynamixel-sdk loop (best of 5 alternating batches of 200), against the wire limit, then a paced run
    at 80 % of ours (``--short`` s, 10).

The emulator runs in its own process (``servotween.sim.emulator.spawn``) so its cost is not counted as ours;
the servos drive a generated MJCF of independent XM430-like joints. A ``no_reply`` fault is counted rather
than stopping the run. Each case also prints how late the emulator's replies went out (written minus due,
p50 / p99, from the emulator process itself): when that stays far below the period, the emulator is not
what limits the rate.

The host talks to the emulator over TCP (``socket://``) by default: the emulator then takes each packet's
arrival from the kernel's receive time. ``--pty`` uses its pseudo-terminal instead, whose bytes each way
wait for a kernel worker thread (tens of µs, milliseconds on a busy machine). ``--priority`` runs this
process and the emulator's at nice -10, ``--realtime`` under SCHED_FIFO (as a real-time control loop runs).

Usage: python bench/bench_dynamixel.py [--seconds 30] [--short 10] [--only a|b|c] [--pty] [--priority|--realtime]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from dynamixel_sdk import COMM_SUCCESS, GroupSyncRead, GroupSyncWrite, PacketHandler

from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.player import Player
from servotween.controller.engine.runner import LoopSettings, Pipeline, StopFlag, run
from servotween.controller.engine.safety import SafetyFilter
from servotween.controller.engine.stats import RunStats
from servotween.controller.terms import DEG
from servotween.hardware.backend import DynamixelBackend
from servotween.hardware.budget import BusBudget
from servotween.hardware.port import UrlPortHandler
from servotween.hardware.settings import BusSettings, ServoJoint
from servotween.sim.emulator import ServoSpec, spawn
from _common import machine, print_rows

ARM = ["base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper"]
MODEL = "XM430-W350"
SLACK = None
"""The backend's reply slack: None, a program's at the other end (10 ms, a URL or a pseudo-terminal): a reply
the machine's load delays past a serial line's 1.5 ms would time out, and the next request would queue behind
the late reply on the emulator's modelled bus."""


LATENCY_MS = 0.0
"""The port's latency as a config's ``dynamixel.latency_ms`` gives it: 0, as for a pseudo-terminal (over TCP the
backend would otherwise measure it by PINGs at start-up, and the machine's load would set the bus budget)."""
TCP = True
"""Talk to the emulator over TCP (socket://); False (--pty): over its pseudo-terminal."""
PRIORITY: str | None = None
"""How this process and the emulator's run: None (as started), ``nice`` (--priority: nice -10) or ``fifo``
(--realtime: SCHED_FIFO priority 10, a real-time control loop's usual standing on Linux)."""


def raise_priority(pid: int = 0, how: str | None = None) -> bool:
    """Give process ``pid`` (0: this one) the standing ``how`` (default :data:`PRIORITY`), where permitted."""
    import os

    how = how or PRIORITY
    try:
        if how == "fifo":
            os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(10))
        elif how == "nice":
            os.setpriority(os.PRIO_PROCESS, pid, -10)
        return how is not None
    except (PermissionError, OSError, AttributeError):
        return False


def standing(pid: int) -> str:
    """How process ``pid`` is scheduled, for the report: ``SCHED_FIFO 10``, ``nice -10``, …"""
    import os

    policy = os.sched_getscheduler(pid)
    if policy == os.SCHED_FIFO:
        return f"SCHED_FIFO {os.sched_getparam(pid).sched_priority}"
    return f"nice {os.getpriority(os.PRIO_PROCESS, pid)}"


def warm_up(port: str, baud: int, timeout: float = 10.0) -> None:
    """Ping ID 1 until it answers promptly three times in a row (a fresh emulator process first brings its
    physics up to the wall clock)."""
    handler = UrlPortHandler(port, slack_s=0.1)
    handler.setBaudRate(baud)
    ph = PacketHandler(2.0)
    try:
        quick, end = 0, time.monotonic() + timeout
        while quick < 3 and time.monotonic() < end:
            t = time.perf_counter()
            _, result, _ = ph.ping(handler, 1)
            quick = quick + 1 if result == COMM_SUCCESS and time.perf_counter() - t < 0.005 else 0
    finally:
        handler.close()


def rack_mjcf(n: int, directory: Path) -> Path:
    """An MJCF of ``n`` independent XM430-like hinge joints (servo horns on a rack), one position actuator each."""
    bodies = "\n".join(
        f'    <body pos="{0.06 * i:.2f} 0 0.1"><joint name="j{i}" class="servo" range="-180 180"/>'
        f'<geom type="box" size="0.02 0.005 0.03" pos="0 0 0.03" mass="0.05"/></body>' for i in range(n))
    actuators = "\n".join(f'    <position joint="j{i}" class="servo"/>' for i in range(n))
    text = f"""<mujoco model="rack{n}">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default><default class="servo">
    <joint type="hinge" damping="0.9" armature="0.045" frictionloss="0.03"/>
    <position kp="21" kv="0.3" forcerange="-4.1 4.1" inheritrange="1"/>
  </default></default>
  <worldbody>
{bodies}
  </worldbody>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""
    path = directory / f"rack{n}.xml"
    path.write_text(text)
    return path


def bus(n: int, directory: Path, arm: bool = False) -> tuple[list[str], str]:
    """Joint names and MJCF for ``n`` servos: a rack of independent joints, or the bundled arm (6)."""
    if arm:
        return ARM, "builtin:arm"
    return [f"j{i}" for i in range(n)], str(rack_mjcf(n, directory))


def animation(joints: list[str], directory: Path):
    """A looping wave over every joint: ±20° at 0.5 Hz with pchip, phase-shifted joint by joint."""
    lines = ["name: bench", "keyframes:"]
    for k in range(5):
        pose = ", ".join(f"{j}: {20.0 * math.sin(math.pi * (k / 2 + i / len(joints))):.3f}"
                         for i, j in enumerate(joints))
        lines += [f"  - t: {k * 0.5}", f"    pose: {{{pose}}}"]
    path = directory / "bench.yaml"
    path.write_text("\n".join(lines) + "\n")
    return compile_animation(load_animation(path))


class Loop:
    """A backend on an emulator process and the engine objects for one tick."""

    def __init__(self, n: int, baud: int, rate: float, fast: bool, directory: Path, no_reply_s: float = 0.1):
        joints, model = bus(n, directory)
        self.emulator = spawn([ServoSpec(i + 1, MODEL, j) for i, j in enumerate(joints)], "--wire-time",
                              "--baud", str(baud), *(("--tcp", "0") if TCP else ()), model=model)
        try:
            self._start(n, baud, rate, fast, directory, no_reply_s, joints)
        except BaseException:
            self.emulator.stop()                    # never left running behind a failed start
            raise

    def _start(self, n: int, baud: int, rate: float, fast: bool, directory: Path, no_reply_s: float,
               joints: list[str]) -> None:
        if PRIORITY:
            raise_priority(self.emulator.proc.pid)
        self.standing = standing(self.emulator.proc.pid)
        self.port = self.emulator.url if TCP else self.emulator.port
        warm_up(self.port, baud)
        self.backend = DynamixelBackend([ServoJoint(j, i + 1, MODEL) for i, j in enumerate(joints)],
                                        BusSettings(self.port, baud, fast_sync_read=fast, no_reply_s=no_reply_s,
                                                    latency_ms=LATENCY_MS), rate,
                                        slack_s=SLACK)
        self.baud = baud
        self.backend.open()
        assert self.backend.fast_sync_read == fast
        specs = list(self.backend.joints)
        state = self.backend.read_state()
        self.motion = animation(joints, directory).bind([s.name for s in specs], [DEG] * n, state.position)
        n_ = len(specs)
        self.limits = JointLimits(np.array([s.lower for s in specs]), np.array([s.upper for s in specs]),
                                  np.full(n_, 240 * DEG), np.full(n_, 1200 * DEG))
        self.player = Player(self.motion, self.limits, loops=0)
        self.safety = SafetyFilter(self.limits, state.position)
        self.budget = self.backend.budget
        self.backend.write_goals(state.position)
        self.backend.set_torque(True)
        self.player.start(state.position)
        self.stats = RunStats([s.name for s in specs], rate, np.ones(n_), ("rad",) * n_, 1e9, 1 << 16)
        self.t = 0.0

    def tick(self, dt: float) -> np.ndarray:
        """One whole tick, as the runner does it (without its sleep); the command (rad)."""
        cmd = self.safety.apply(self.player.step(dt), dt)
        state = self.backend.read_state()
        self.backend.write_goals(cmd)
        self.t += dt
        self.stats.record(self.t, 0.0, cmd, state.position)
        return cmd

    def close(self) -> None:
        try:
            self.backend.set_torque(False)
            self.backend.close()
        finally:
            self.emulator.stop()


def paced(loop: Loop, rate: float, seconds: float) -> RunStats:
    """The real control loop (runner.run) at ``rate`` (the loop's own) for ``seconds``."""
    flag = StopFlag()

    def on_tick(stats):
        if stats.duration >= seconds:
            flag.request()

    state = loop.backend.read_state()
    player = Player(loop.motion, loop.limits, loops=0)
    safety = SafetyFilter(loop.limits, state.position)
    settings = LoopSettings(rate, expected_ticks=int(rate * (seconds + 5)), faults={"no_reply": "warn"})
    return run(loop.backend, Pipeline(player, safety), settings, stop=flag, on_tick=on_tick)  # no_reply: counted


class Bare:
    """dynamixel-sdk as its examples use it, on a loop's port: one Sync Write of every goal (GroupSyncWrite),
    one Fast Sync Read or Sync Read (GroupSyncRead), getData for each servo."""

    def __init__(self, loop: Loop, fast: bool):
        if TCP:                                                     # one client at a time: the backend's
            port = loop.backend._port
            self.own = False
        else:                                                       # its own handle on the emulator's pty
            port = UrlPortHandler(loop.port)
            port.setBaudRate(loop.baud)
            self.own = True
        self.port = port
        ph = PacketHandler(2.0)
        self.ids = [j.servo_id for j in loop.backend.joints]
        self.fast = fast
        self.write = GroupSyncWrite(port, ph, 116, 4)
        self.read = GroupSyncRead(port, ph, 132, 4)
        state = loop.backend.read_state()
        self.goals = [2048 + round(p / (2 * math.pi / 4096)) for p in state.position]
        for sid, g in zip(self.ids, self.goals):
            self.write.addParam(sid, list(int(g).to_bytes(4, "little")))
            self.read.addParam(sid)

    def cycle(self, goals: list[int] | None = None) -> None:
        """One cycle writing ``goals`` (ticks; default: the pose at start)."""
        for sid, goal in zip(self.ids, self.goals if goals is None else goals):
            self.write.changeParam(sid, list(int(goal & 0xFFFFFFFF).to_bytes(4, "little")))
        self.write.txPacket()
        try:
            result = self.read.fastSyncRead() if self.fast else self.read.txRxPacket()
        except IndexError:      # the SDK indexes past a short reply (a late status packet of another
            return              # transaction taken for the fast one); timed as it costs
        if result == COMM_SUCCESS:
            for sid in self.ids:
                if self.read.isAvailable(sid, 132, 4):
                    self.read.getData(sid, 132, 4)


    def close(self) -> None:
        if self.own:
            self.port.close()


def unpaced_rate(cycle, seconds: float) -> float:
    """Cycles per second of ``cycle`` run back to back for ``seconds``."""
    for _ in range(50):
        cycle()
    count, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        cycle()
        count += 1
    return count / (time.perf_counter() - t0)


def emulator_row(timing: dict[str, float], what: str = "") -> tuple[str, str, str]:
    """The emulator's reply lateness (and how far its physics trailed) of one stretch of a run."""
    ms = {k: v * 1e3 for k, v in timing.items() if k != "replies" and k != "catch_ups"}
    return (f"    emulator{what}: replies late p50 / p99 (physics trailing p50 / p99)",
            f"{ms['late_p50']:.3f} / {ms['late_p99']:.3f} ms ({ms['lag_p50']:.2f} / {ms['lag_p99']:.2f} ms)",
            f"{timing['replies']:.0f} replies")


def lateness_rows(stats: RunStats) -> list[tuple[str, str, str]]:
    p99 = stats.lateness_percentile(99)
    return [
        ("    lateness p50 / p99 / max",
         f"{stats.lateness_percentile(50):.3f} / {p99:.3f} / {stats.lateness_percentile(100):.2f} ms",
         "p99 ≤ 1 ms" + (" ✓" if p99 <= 1.0 else " ✗")),
        ("    ticks / skipped / late / stale readings / faults",
         f"{stats.ticks} / {stats.skipped} / {stats.late_fraction * 100:.2f} % / {stats.stale_readings} / "
         f"{len(stats.faults)}", ""),
    ]


def case_a(seconds: float, directory: Path) -> list[tuple[str, str, str]]:
    rows = []
    for fast in (True, False):
        wire = BusBudget(6, 1_000_000, 2, fast).cycle_s
        loop = Loop(6, 1_000_000, 0.8 / wire, fast, directory)
        try:
            bare = Bare(loop, fast)
            loop.emulator.timing()
            ceiling = unpaced_rate(bare.cycle, 3.0)
            bare_timing = loop.emulator.timing()
            bare.close()
        finally:
            loop.close()
        rate = 0.8 / wire
        loop = Loop(6, 1_000_000, rate, fast, directory)
        try:
            loop.emulator.timing()
            stats = paced(loop, rate, seconds)
            timing = loop.emulator.timing()
            emulator_at = loop.standing
        finally:
            loop.close()
        name = "Fast Sync Read" if fast else "Sync Read"
        rows += [(f"(a) 6 servos, 1 Mbps, {name}: wire {wire * 1e3:.2f} ms = {1 / wire:.0f} Hz; bare SDK against "
                  f"the emulator, unpaced: {ceiling:.0f} Hz ({100 * ceiling * wire:.0f} %)",
                  f"played at {rate:.0f} Hz for {stats.duration:.0f} s",
                  f"{100 * rate * wire:.0f} % of the wire limit")]
        rows += lateness_rows(stats)
        rows += [emulator_row(timing, f" (at {emulator_at})"), emulator_row(bare_timing, " (bare SDK, unpaced)")]
    return rows


def compare(loop: Loop, dt: float, batches: int, per_batch: int) -> tuple[list[float], list[float]]:
    """Seconds per cycle of our whole tick and of the bare SDK loop, in alternating batches; the bare loop
    replays the goals of the batch before it (the emulator's physics costs more when the joints move)."""
    bare = Bare(loop, True)
    to_ticks = 4096 / (2 * math.pi)
    ours_b, bare_b = [], []
    try:
        loop.tick(dt)
        loop.emulator.timing()
        for _ in range(batches):
            cmds = []
            t = time.perf_counter()
            for _ in range(per_batch):
                cmds.append(loop.tick(dt))
            ours_b.append((time.perf_counter() - t) / per_batch)
            goals = [[2048 + int(round(c * to_ticks)) for c in cmd] for cmd in cmds]
            t = time.perf_counter()
            for g in goals:
                bare.cycle(g)
            bare_b.append((time.perf_counter() - t) / per_batch)
    finally:
        bare.close()
    return ours_b, bare_b


def case_b(directory: Path, batches: int = 15, per_batch: int = 200) -> list[tuple[str, str, str]]:
    rate = 0.8 / BusBudget(6, 1_000_000, 2, True).cycle_s                  # the rate of (a)
    loop = Loop(6, 1_000_000, rate, True, directory, no_reply_s=1e9)      # always ask every servo, as the SDK does
    try:
        ours_b, bare_b = compare(loop, 1.0 / rate, batches, per_batch)
        timing = loop.emulator.timing()
        wire = loop.budget.cycle_s
    finally:
        loop.close()
    ours, ref = min(ours_b), min(bare_b)        # a shared machine's noise only adds time: the best batch
    ratio = ours / ref
    median = statistics.median(ours_b) / statistics.median(bare_b)
    return [
        (f"(b) host time per cycle, 6 servos, 1 Mbps, Fast Sync Read (wire {wire * 1e3:.2f} ms), best of "
         f"{batches} alternating batches of {per_batch}", "", ""),
        ("    servotween tick (Player, SafetyFilter, read_state, write_goals, stats)", f"{ours * 1e3:.3f} ms", ""),
        ("    bare dynamixel-sdk Sync Write + Fast Sync Read", f"{ref * 1e3:.3f} ms", ""),
        ("    ratio (of the medians)", f"{ratio:.3f}× ({median:.3f}×)", "≤ 1.3×" + (" ✓" if ratio <= 1.3 else " ✗")),
        emulator_row(timing, " (both loops)"),
    ]


def case_c(short: float, directory: Path) -> list[tuple[str, str, str]]:
    rows = [("(c) servos, baud: wire limit Fast / Sync", "unpaced, Fast Sync Read: ours / bare SDK", "")]
    for n in (6, 12, 20):
        for baud in (1_000_000, 4_000_000):
            fast_wire = BusBudget(n, baud, 2, True).cycle_s
            sync_wire = BusBudget(n, baud, 2, False).cycle_s
            loop = Loop(n, baud, 0.8 / fast_wire, True, directory, no_reply_s=1e9)
            try:
                ours_b, bare_b = compare(loop, fast_wire, 5, 200)
                unpaced = loop.emulator.timing()
            finally:
                loop.close()
            ours, bare = 1.0 / min(ours_b), 1.0 / min(bare_b)
            rate = 0.8 * ours
            loop = Loop(n, baud, rate, True, directory)
            try:
                loop.emulator.timing()
                stats = paced(loop, rate, short)
                timing = loop.emulator.timing()
            finally:
                loop.close()
            rows.append((f"    {n} servos, {baud / 1e6:g} Mbps: {1 / fast_wire:.0f} / {1 / sync_wire:.0f} Hz",
                         f"{ours:.0f} / {bare:.0f} Hz ({100 * ours * fast_wire:.0f} % of the wire limit); emulator "
                         f"late p99 {unpaced['late_p99'] * 1e3:.3f} ms",
                         f"at {rate:.0f} Hz for {stats.duration:.0f} s: p99 {stats.lateness_percentile(99):.3f} ms, "
                         f"{stats.late_fraction * 100:.2f} % late; emulator late p99 "
                         f"{timing['late_p99'] * 1e3:.3f} ms"))
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=30.0, help="length of each run of (a) (default 30)")
    p.add_argument("--short", type=float, default=10.0, help="length of each paced run of (c) (default 10)")
    p.add_argument("--only", choices=("a", "b", "c"), help="run one measurement")
    p.add_argument("--priority", action="store_true",
                   help="run this process and the emulator's at nice -10 (needs the permission)")
    p.add_argument("--realtime", action="store_true",
                   help="run this process and the emulator's under SCHED_FIFO, priority 10 (needs the permission)")
    p.add_argument("--pty", action="store_true",
                   help="talk to the emulator over its pseudo-terminal instead of TCP (socket://)")
    args = p.parse_args(argv)
    global PRIORITY, TCP
    PRIORITY = "fifo" if args.realtime else "nice" if args.priority else None
    if PRIORITY is not None and not raise_priority():
        print(f"cannot raise the priority ({PRIORITY}): running as started", file=sys.stderr)
        PRIORITY = None
    TCP = not args.pty
    print(machine())
    with open("/proc/loadavg") as f:
        print(f"load average at start: {' '.join(f.read().split()[:3])}; this process at {standing(0)}")
    print("Dynamixel backend on dynamixel-sdk against the emulator in its own process (--wire-time), "
          f"Return Delay 0, over {'TCP' if TCP else 'its pseudo-terminal'}")
    rows: list[tuple[str, str, str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        if args.only in (None, "a"):
            rows += case_a(args.seconds, directory)
        if args.only in (None, "b"):
            rows += case_b(directory)
        if args.only in (None, "c"):
            rows += case_c(args.short, directory)
    print_rows(rows, 34)
    return 0


if __name__ == "__main__":
    sys.exit(main())
