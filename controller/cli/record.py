"""`servotween record`: teach mode. Poses given to a compliant robot by hand become an animation file.

- The chosen joints (``--joints``, default all) are relaxed (torque off: compliant, still measured), the others
  hold where they are. Every tick the relaxed joints' goals follow their measured positions, so turning their
  torque on again at the end does not move them.
- Keyframes: each Enter captures the pose of the chosen joints; its time is the time since the first capture
  (or ``k × --spacing``). ``--continuous HZ`` instead samples the pose HZ times a second from the start and,
  at the end, keeps the fewest samples as keys whose ``--method`` curve reproduces every sample within
  ``--tolerance`` (config units) — :func:`servotween.interp.reduce.fewest_keys`.
- ``q`` (or the end of standard input) ends the recording and writes the file, then the relaxed joints are
  powered again where they are. Ctrl-C ends it without writing (exit 130). The output is never overwritten
  without ``--force``.

Input: keys from a terminal (cbreak: Enter, q), else lines from standard input (an empty line captures, ``q``
ends), or an :class:`InputSource` given by a caller (scripts, tests). On a simulated robot ``--viewer`` lets
the joints be moved with the mouse (MuJoCo's perturbation: double-click a link, Ctrl + drag).
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Protocol, Sequence

import numpy as np

from servotween.controller.document.animation import METHODS, load_animation
from servotween.controller.document.config import RobotConfig, load_robot_config
from servotween.controller.document.source import suggest
from servotween.controller.engine.backend import Backend
from servotween.controller.engine.runner import StopFlag
from .terminal import stop_on_signals
from servotween.controller.errors import EXIT_HARDWARE, EXIT_INTERRUPTED, EXIT_OK, BackendError, UserError
from servotween.controller.output import claim_output, open_output
from servotween.controller.terms import unit_factors

from servotween.controller.session.backends import Connection, config_errors, make_robot
from servotween.controller.document.bundled import bundled_robot_name
from servotween.controller.document.config import robot_of
from servotween.controller.session.robot import joint_limits
from .terminal import Keys

CAPTURE, QUIT = "capture", "quit"
DECIMALS = 4
"""Positions and times are written with this many decimals (config units, seconds)."""
LIMIT_SHARE = 0.95
"""A stream's keys keep its curve within this share of the joints' velocity and acceleration limits."""


class InputSource(Protocol):
    """Where the user's commands come from: :data:`CAPTURE` and :data:`QUIT` events."""

    def poll(self, t: float) -> list[str]:
        """The events since the last call; ``t`` is the recording's time (s). Never blocks."""
        ...


class _TerminalKeys:
    """Enter captures, q ends (a terminal in cbreak mode)."""

    def __init__(self, keys: Keys):
        self._keys = keys

    def poll(self, t: float) -> list[str]:
        out = []
        for key in self._keys.poll():
            if key in "\r\n":
                out.append(CAPTURE)
            elif key in "qQ":
                out.append(QUIT)
        return out


class _StdinLines:
    """An empty line (or any other) captures, ``q`` or the end of input ends; read in a thread."""

    def __init__(self, stream=None):
        self._q: queue.Queue[str] = queue.Queue()
        stream = sys.stdin if stream is None else stream
        threading.Thread(target=self._read, args=(stream,), daemon=True).start()

    def _read(self, stream) -> None:
        for line in stream:
            self._q.put(QUIT if line.strip().lower() == "q" else CAPTURE)
        self._q.put(QUIT)

    def poll(self, t: float) -> list[str]:
        out = []
        while True:
            try:
                out.append(self._q.get_nowait())
            except queue.Empty:
                return out


@dataclass
class Capture:
    """What a teach session captured, in SI.

    Attributes:
        times: seconds since the recording started, shape (m,): when each reading began (the backend's time of
            the reading; in a stream, after a reading that failed, that one's).
        poses: the chosen joints' positions, shape (m, k), SI.
        captured: the recording times (s) of the Enter presses (keyframe mode).
        finished: ended by the user (q, the end of input, the viewer closed), not by a signal.
        spans: how long each reading took (s), shape (m,): the positions were taken between ``times`` and
            ``times + spans`` (a bus read samples when its request arrives, and its reply may come late).
        unpowered: why powering the relaxed joints again at the end failed (the bus's error), or None: the
            capture is kept, the joints may still be without torque.
    """

    times: np.ndarray
    poses: np.ndarray
    captured: list[float]
    spans: np.ndarray
    finished: bool = True
    unpowered: BackendError | None = None


@dataclass(frozen=True)
class Sampling:
    """How a recording takes its keys: one per capture (keyframe mode: ``spacing`` s apart, else at their capture
    times), or ``continuous_hz`` samples a second (continuous mode)."""

    continuous_hz: float | None = None
    spacing: float | None = None

    def key_times(self, since_first: np.ndarray) -> np.ndarray:
        """Keyframe mode: the key times (s) of captures taken ``since_first`` s after the first, shape (m,)."""
        return self.spacing * np.arange(since_first.size) if self.spacing is not None else since_first


def teach(backend: Backend, chosen: Sequence[int], rate_hz: float, source: InputSource, *,
          sampling: Sampling = Sampling(), flag: StopFlag | None = None,
          on_tick: Callable[[float], None] | None = None, say: Callable[[str], None] = print) -> Capture:
    """Relax the ``chosen`` joints of an open backend, hold the others, and record until :data:`QUIT`.

    Every control tick (``rate_hz``, on the backend's clock) reads the state and writes goals: the hold pose
    for held joints, the measured position for relaxed ones. Keyframe mode records the pose at each
    :data:`CAPTURE` (and says each key with its time as the file will hold it); continuous mode records it
    every 1/``sampling.continuous_hz`` s. A sample's time is the backend's
    time of its reading (``RobotState.time``: when a bus read's request went out, the physics time of a
    simulation), not when the tick ran, and how long the reading took is kept with it (``spans``; after a
    reading that failed, from that one's request: a late reply to it may have answered this one).
    ``on_tick(t)`` runs after each tick's writes (a script's hook). At the end the relaxed joints are powered
    again where they are; if the bus fails then, the capture is still returned, with the error
    (:attr:`Capture.unpowered`).
    """
    flag = flag or StopFlag()
    clock = backend.clock
    state = backend.read_state()
    goals = state.position.copy()
    backend.write_goals(goals)
    backend.set_torque(True)
    relaxed = list(chosen)
    backend.set_torque(False, relaxed)
    idx = np.asarray(relaxed, dtype=int)
    period = 1.0 / rate_hz
    sample_every = None if sampling.continuous_hz is None else 1.0 / sampling.continuous_hz
    times: list[float] = []
    spans: list[float] = []
    poses: list[np.ndarray] = []
    captured: list[float] = []
    t0 = clock.now()
    k = 0
    next_sample = 0.0
    missed: float | None = None       # the request time of the last tick's reading, when it failed
    finished = False
    unpowered: BackendError | None = None
    try:
        while not flag.requested:
            k += 1
            clock.sleep_until(t0 + k * period)
            before = clock.now()
            state = backend.read_state()
            t = state.time - t0
            # The reading was taken between its request and its reply, or, after a reading that failed, perhaps
            # at that one's request (a late reply to it may have answered this one).
            start = t if missed is None else missed
            span = t + (clock.now() - before) - start
            goals[idx] = state.position[idx]
            backend.write_goals(goals)
            fresh = state.stale is None or not state.stale[idx].any()     # a failed reading is no sample
            missed = t if state.stale is not None and state.stale.any() else None
            if sample_every is not None and fresh and t >= next_sample - 1e-9:
                times.append(start)
                spans.append(span)
                poses.append(state.position[idx].copy())
                # The next on the HZ grid, but never closer than 3/4 of a period after a late one: samples
                # bunched by a late tick would read the same motion twice, a key's worth of jitter apart.
                next_sample = max(next_sample + sample_every, t + 0.75 * sample_every)
            for event in source.poll(t):
                if event == QUIT:
                    finished = True
                    flag.request()
                elif event == CAPTURE and sample_every is None and not fresh:
                    say("no keyframe: this tick's reading failed; press Enter again")
                elif event == CAPTURE and sample_every is None and sampling.spacing is None and captured and (
                        t <= captured[-1]):      # two presses read at once: one key time, twice
                    say(f"no keyframe: keyframe {len(captured) - 1} was captured at this time already")
                elif event == CAPTURE and sample_every is None:
                    times.append(t)
                    spans.append(span)
                    poses.append(state.position[idx].copy())
                    captured.append(t)
                    written = sampling.key_times(np.asarray(captured) - captured[0])[-1]
                    say(f"keyframe {len(captured) - 1} at {_number(written)} s")      # its t: in the file
            if on_tick is not None:
                on_tick(t)
            if getattr(backend, "stop_requested", False):
                finished = True
                flag.request()
    finally:
        if not flag.aborted:
            try:
                state = backend.read_state()
                goals[idx] = state.position[idx]
                backend.write_goals(goals)
                backend.set_torque(True, relaxed)
            except BackendError as exc:      # what was recorded is kept: the file is written, then this said
                unpowered = exc
    k_joints = len(relaxed)
    return Capture(np.array(times), np.array(poses).reshape(-1, k_joints), captured, np.array(spans),
                   finished, unpowered)


# --------------------------------------------------------------------------------------------- the file
def keyframes(rec: Capture, scale: np.ndarray, *, spacing: float | None = None,
              tolerance: float | None = None, method: str = "pchip",
              limits: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Key times (s, from 0) and poses (config units, shape (n, k)) of a recording.

    Keyframe mode: one key per capture, at its time since the first (or ``index × spacing``). Continuous mode
    (``tolerance`` given): the fewest samples whose ``method`` curve comes within ``tolerance`` of every
    sample somewhere while its reading was under way (``rec.spans``), the rounding of the file's values
    included; with ``limits`` (velocity and acceleration per joint, config units) the curve is also kept within
    :data:`LIMIT_SHARE` of them where the samples allow (a motion recorded within them gives a file ``check``
    passes).
    """
    from servotween.interp import InterpolationError
    from servotween.interp.reduce import fewest_keys

    values = rec.poses * scale
    t = Sampling(spacing=spacing).key_times(rec.times - (rec.times[0] if rec.times.size else 0.0))
    if tolerance is None or t.size <= 2:
        return t, values
    margin = 0.5 * 10.0 ** -DECIMALS
    try:
        bounds = {} if limits is None else {"velocity": LIMIT_SHARE * limits[0],
                                            "acceleration": LIMIT_SHARE * limits[1]}
        keep = fewest_keys(t, values, max(tolerance - margin, 0.5 * tolerance), method, late=rec.spans, **bounds)
    except InterpolationError as e:
        raise UserError(f"--method {method}: {e}; choose another method or a larger --tolerance") from None
    return t[keep], values[keep]


def animation_text(name: str, units: str, method: str, joints: Sequence[str], times: np.ndarray,
                   poses: np.ndarray, robot: str) -> str:
    """The animation file (YAML) for keys at ``times`` with ``poses`` (config units) of ``joints``, recorded on
    ``robot`` (its ``robot:``: a bundled robot's name, or the config's path relative to the file)."""
    lines = [f"# Recorded by `servotween record` on robot {robot}.",
             f"name: {name}", f"robot: {json.dumps(robot) if _needs_quotes(robot) else robot}", f"units: {units}",
             f"interpolation: {method}",
             f"joints: [{', '.join(joints)}]", "keyframes:"]
    for t, pose in zip(times, poses):
        entries = ", ".join(f"{j}: {_number(v)}" for j, v in zip(joints, pose))
        lines.append(f"  - {{t: {_number(t)}, pose: {{{entries}}}}}")
    return "\n".join(lines) + "\n"


def _needs_quotes(text: str) -> bool:
    """Whether ``text`` must be quoted to read back as itself, a YAML string."""
    import yaml

    try:
        return yaml.safe_load(text) != text or "#" in text
    except yaml.YAMLError:
        return True


def robot_reference(config_path: Path, output: Path) -> str:
    """How a recorded file names the robot it was recorded on: a bundled robot's name, else the config's path
    relative to the file's folder."""
    return bundled_robot_name(config_path) or os.path.relpath(config_path.resolve(), output.resolve().parent)


def _number(x: float) -> str:
    text = f"{round(float(x), DECIMALS):.{DECIMALS}f}".rstrip("0")
    return text + "0" if text.endswith(".") else text


# ----------------------------------------------------------------------------------------- the command
def add_arguments(s: argparse.ArgumentParser, positive: Callable[[str], float]) -> None:
    s.add_argument("--robot", help="robot config file, or a bundled robot: arm (default), head")
    s.add_argument("-o", "--output", required=True, metavar="FILE", help="the animation file to write (.yaml)")
    s.add_argument("--joints", help="comma-separated joints to relax and record (default: all)")
    s.add_argument("--spacing", type=positive, metavar="S", help="keyframes S seconds apart (default: the "
                   "time between captures)")
    s.add_argument("--continuous", type=positive, metavar="HZ", help="sample HZ times a second and keep the "
                   "fewest keyframes that reproduce the stream within --tolerance")
    s.add_argument("--tolerance", type=positive, metavar="TOL", help="--continuous: largest error allowed, in the "
                   "config's units (default 0.5 deg, 0.01 rad, 1 mm)")
    s.add_argument("--method", default="pchip", help="interpolation method of the file (default pchip)")
    s.add_argument("--port", help="serial port or pyserial URL (overrides the config)")
    s.add_argument("--rate", type=positive, help="control rate in Hz (default: config)")
    s.add_argument("--viewer", action="store_true", help="simulation only: open MuJoCo's viewer to move joints")
    s.add_argument("--fast", action="store_true", help="simulation only: lock-step (for scripted input)")
    s.add_argument("--force", action="store_true", help="overwrite an existing output file")


def run(args: argparse.Namespace, source: InputSource | None = None,
        on_tick: Callable[[Backend, float], None] | None = None) -> int:
    """Record (see the module docstring); ``source`` and ``on_tick`` let a script drive it."""
    robot_path = robot_of(args.robot)
    config = load_robot_config(robot_path)
    claim_output(args.output, args.force, "animation")
    chosen_names = _chosen(config, args.joints)
    if args.method not in METHODS:
        raise UserError(f"--method: unknown method {args.method!r}{suggest(args.method, list(METHODS))}; "
                        f"expected one of: {', '.join(METHODS)}")
    if args.tolerance is not None and args.continuous is None:
        raise UserError("--tolerance: only with --continuous HZ")
    if args.continuous is not None and args.spacing is not None:
        raise UserError("--spacing: not with --continuous (sample times come from HZ)")
    rate = args.rate or config.rate_hz
    if args.continuous is not None and args.continuous > rate:
        raise UserError(f"--continuous {args.continuous:g}: at most the control rate, {rate:g} Hz")
    robot = make_robot(config, Connection(fast=args.fast, viewer=args.viewer, port=args.port, rate_hz=rate))
    backend = robot.backend
    flag = StopFlag()
    try:
        with config_errors(config):
            backend.open()
        specs = list(backend.joints)
        names = [s.name for s in specs]
        chosen = [names.index(n) for n in chosen_names]
        to_units, unit_names = unit_factors([specs[i].kind for i in chosen], config.units)
        tolerance = args.tolerance
        if args.continuous is not None and tolerance is None:
            tolerance = {"deg": 0.5, "rad": 0.01}[config.units] if all(u != "m" for u in unit_names) else 0.001
        to = np.asarray(to_units)
        bounds = None
        if tolerance is not None:            # the keys are kept within the limits: known before recording
            limits = joint_limits(config, [specs[i] for i in chosen])
            bounds = (limits.velocity * to, limits.acceleration * to)
        what = (f"sampling {args.continuous:g} times a second; q ends" if args.continuous is not None
                else "Enter captures a keyframe, q ends and writes the file")
        print(f"recording {', '.join(chosen_names)} on {config.name}: torque off, move them by hand; {what}",
              flush=True)
        with stop_on_signals(flag), Keys() as keys:
            src = source if source is not None else (_TerminalKeys(keys) if keys.active else _StdinLines())
            hook = (lambda t: on_tick(backend, t)) if on_tick is not None else None
            rec = teach(backend, chosen, rate, src, sampling=Sampling(args.continuous, args.spacing), flag=flag,
                        on_tick=hook, say=lambda line: print(line, flush=True))
    finally:
        backend.close()
    if not rec.finished:
        print("servotween: interrupted: nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    if rec.times.size == 0:
        raise UserError("nothing was captured: press Enter to capture a keyframe before q "
                        "(or record with --continuous HZ)")
    times, poses = keyframes(rec, to, spacing=args.spacing, tolerance=tolerance, method=args.method,
                             limits=bounds)
    text = animation_text(Path(args.output).stem, config.units, args.method, chosen_names, times, poses,
                          robot_reference(config.source, Path(args.output)))
    with open_output(args.output, args.force, "animation") as f:
        f.write(text)
    load_animation(args.output)                     # what was written loads
    detail = (f" from {rec.times.size} samples within {tolerance:g} {unit_names[0] if unit_names else ''}"
              if args.continuous is not None else "")
    print(f"wrote {args.output}: {len(times)} keyframe{'s' * (len(times) != 1)}{detail}, "
          f"{times[-1] - times[0] if len(times) else 0.0:.2f} s")
    if rec.unpowered is not None:
        print(f"servotween: {args.output} is written, but powering {', '.join(chosen_names)} again failed: "
              f"{rec.unpowered}; they may still be without torque", file=sys.stderr)
        return EXIT_HARDWARE
    return EXIT_OK


def _chosen(config: RobotConfig, joints: str | None) -> list[str]:
    names = list(config.joint_names)
    if not joints:
        return names
    chosen = [j.strip() for j in joints.split(",") if j.strip()]
    for j in chosen:
        if j not in names:
            raise UserError(f"--joints: {config.name} has no joint {j!r}{suggest(j, names)}; its joints are: "
                            f"{', '.join(names)}")
    if len(set(chosen)) != len(chosen):
        raise UserError("--joints: a joint is named twice")
    return [n for n in names if n in chosen]
