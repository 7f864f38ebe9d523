"""Identification of each joint's response (:class:`~.lead.Response`) from a short move of the robot itself.

The move: every joint at once, from where the robot stands, a sum of three sines (about 0.4, 1 and 2.2 Hz,
detuned a little per joint so that one joint's motion is not mistaken for another's) under a minimum-jerk
envelope that starts and ends at rest. Each joint's amplitude is at most ``amplitude`` and small enough that
the move's peak velocity and acceleration stay within half of the joint's limits; the centre is moved inside
the position limits if the start is too close to one. It is played like any animation (blend-in, safety
filter, smooth stop on Ctrl-C), without lag compensation.

The fit, per joint: with ``u`` the goal sent at a tick (held until the next) and ``q`` the measured position,
least squares on ``u − q = time·q̇ + acceleration·q̈ + compliance·τ_hold(q) + friction·sign(q̇) + bias +
Σ_other c_i·q̈_i`` at the middle of each tick (``q``, ``q̇``, ``q̈`` from local cubic fits to the measured
positions over about 80 ms, so quantised readings do not need clean second differences). Friction, bias and
the other joints' accelerations (their inertial coupling) are nuisance terms, not part of the response.
``τ_hold`` is the torque that holds the pose against gravity, from the robot's model; the compliance is kept
only when the move shows it clearly (positive, more than three standard errors, and within a factor of 1.5 of
acceleration / the model's inertia, the same 1 / stiffness),
else it is 0 — identify from a pose where gravity loads the joints to measure it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from servotween.controller.document.motion import Motion
from servotween.controller.terms import MAX_LEAD_ACCELERATION, MAX_LEAD_TIME
from servotween.interp import quintic_hermite

from .backend import Backend
from .lead import Response
from .limits import JointLimits
from .player import Player
from .runner import LoopSettings, Pipeline, StopFlag, run
from .safety import SafetyFilter
from .stats import RunStats

FREQUENCIES = (0.4, 1.0, 2.2)
"""Hz: the move's three sines (joint j's are these times 1 + 0.07·j)."""
DURATION = 6.0
"""s: the move's length (envelope included)."""
RAMP = 1.0
"""s: the envelope's rise and fall."""
LIMIT_SHARE = 0.5
"""Share of each joint's velocity and acceleration limits the move may use."""
SMOOTHING = 0.04
"""s: half-width of the local cubic fits that give position, velocity and acceleration."""
STIFFNESS_AGREEMENT = 1.5
"""A compliance is kept when the stiffness it implies is within this factor of acceleration / inertia's."""


@dataclass(frozen=True)
class Fit:
    """One joint's identified response and how well it explains the move.

    Attributes:
        response: the response (SI).
        lag_rms: RMS of goal − position over the move (SI): how far the joint trails its goal uncompensated.
        residual_rms: RMS of what the response leaves unexplained (SI).
        gravity: whether a compliance was identified (else it is 0).
    """

    response: Response
    lag_rms: float
    residual_rms: float
    gravity: bool


def _envelope(t: np.ndarray, duration: float, ramp: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-jerk rise over ``ramp`` s, flat, fall over the last ``ramp`` s: value, first, second derivative."""
    w, dw, ddw = np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
    for mask, u, sign in ((t < ramp, t / ramp, 1.0), (t > duration - ramp, (duration - t) / ramp, -1.0)):
        x = u[mask]
        w[mask] = x ** 3 * (10 - 15 * x + 6 * x * x)
        dw[mask] = sign * 30 * x * x * (1 - x) ** 2 / ramp
        ddw[mask] = 60 * x * (1 - x) * (1 - 2 * x) / ramp ** 2
    return w, dw, ddw


def excitation(limits: JointLimits, start: np.ndarray, amplitude: np.ndarray, duration: float = DURATION,
               step: float = 0.01) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The identification move sampled every ``step`` s: (times (k,), position, velocity, acceleration (k, n)), SI.

    Args:
        limits: the robot's limits (SI).
        start: the pose it starts from, shape (n,), SI.
        amplitude: the largest excursion per joint, shape (n,), SI (0 keeps a joint still).
    """
    start = np.asarray(start, dtype=float)
    n = start.size
    t = np.arange(0.0, duration + step / 2, step)
    t[-1] = duration
    w, dw, ddw = _envelope(t, duration, RAMP)
    pos, vel, acc = np.empty((t.size, n)), np.empty((t.size, n)), np.empty((t.size, n))
    for j in range(n):
        omega = 2 * math.pi * np.array(FREQUENCIES) * (1 + 0.07 * j)
        phase = 2.0 * np.arange(len(FREQUENCIES)) + 0.9 * j
        share = LIMIT_SHARE / len(FREQUENCIES)
        a = np.minimum(amplitude[j] / len(FREQUENCIES),
                       np.minimum(share * limits.velocity[j] / omega, share * limits.acceleration[j] / omega ** 2))
        lo, up = limits.lower[j], limits.upper[j]
        room = 0.45 * (up - lo)                         # the move spans at most 90 % of the range
        if a.sum() > room:
            a *= room / a.sum()
        centre = min(max(start[j], lo + 1.05 * a.sum()), up - 1.05 * a.sum())
        arg = np.outer(t, omega) + phase
        s = np.sin(arg) @ a
        ds = (np.cos(arg) * omega) @ a
        dds = -(np.sin(arg) * omega ** 2) @ a
        pos[:, j] = centre + w * s
        vel[:, j] = dw * s + w * ds
        acc[:, j] = ddw * s + 2 * dw * ds + w * dds
    return t, pos, vel, acc


def identification_motion(names: Sequence[str], limits: JointLimits, start: np.ndarray, amplitude: np.ndarray,
                          duration: float = DURATION):
    """The identification move as a bound motion on a robot with joints ``names`` (SI, see :func:`excitation`)."""
    t, pos, vel, acc = excitation(limits, start, amplitude, duration)
    motion = Motion(list(names), "rad", quintic_hermite(t, pos, vel, acc), list(range(len(names))),
                    key_times=[0.0, duration], name="identification")
    return motion.bind(list(names), np.ones(len(names)), np.asarray(start, dtype=float))


class Recorder:
    """Collects each tick's command and measurement (the runner's telemetry interface), SI."""

    def __init__(self) -> None:
        self.times: list[float] = []
        self.cmd: list[np.ndarray] = []
        self.meas: list[np.ndarray] = []

    def write(self, time: float, lateness: float, target: np.ndarray, cmd: np.ndarray, meas: np.ndarray,
              faults: str = "") -> None:
        self.times.append(time)
        self.cmd.append(np.array(cmd, dtype=float))
        self.meas.append(np.array(meas, dtype=float))

    def close(self) -> None:
        pass


def _local_cubic(x: np.ndarray, period: float, half: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value, first and second derivative of least-squares cubics over 2·half + 1 samples, at each window's
    centre: shapes (k − 2·half, n)."""
    offsets = np.arange(-half, half + 1) * period
    basis = np.linalg.pinv(np.vander(offsets, 4, increasing=True))      # rows: c0, c1, c2, c3
    windows = np.lib.stride_tricks.sliding_window_view(x, 2 * half + 1, axis=0)   # (k − 2h, n, 2h + 1)
    return windows @ basis[0], windows @ basis[1], windows @ (2.0 * basis[2])


def fit_responses(period: float, cmd: np.ndarray, meas: np.ndarray,
                  holding: Callable[[np.ndarray], np.ndarray] | None = None,
                  velocity_limits: np.ndarray | None = None, inertia: np.ndarray | None = None) -> list[Fit]:
    """Fit each joint's response to a recorded move (see the module docstring).

    Args:
        period: the control period (s); ticks are evenly spaced.
        cmd: goals sent, shape (k, n), SI; ``cmd[i]`` was written at tick i, just after ``meas[i]`` was read.
        meas: measured positions, shape (k, n), SI.
        holding: the model's holding torque (position (n,) -> (n,)), or None (no compliance is fitted).
        velocity_limits: shape (n,), SI; speeds below 2 % of it count as at rest for the friction term.
        inertia: the model's inertia of each joint (kg·m² or kg), shape (n,), or None: a compliance is kept only
            when it agrees within a factor of :data:`STIFFNESS_AGREEMENT` with acceleration / inertia (both are
            1 / stiffness), so a term that merely correlates with the joint's own position is not taken for sag.
    """
    cmd = np.asarray(cmd, dtype=float)
    meas = np.asarray(meas, dtype=float)
    half = max(2, round(SMOOTHING / period))
    if meas.shape[0] < 2 * half + 8:
        raise ValueError(f"a move of {meas.shape[0]} ticks is too short to identify a response")
    q, v, a = _local_cubic(meas, period, half)
    q, v, a = (0.5 * (x[:-1] + x[1:]) for x in (q, v, a))          # the middle of each tick
    u = cmd[half:half + q.shape[0]]
    y = u - q
    torque = np.array([holding(p).copy() for p in q]) if holding is not None else None
    slow = 0.02 * (velocity_limits if velocity_limits is not None else np.abs(v).max(axis=0))
    fits = []
    for j in range(y.shape[1]):
        friction = np.where(np.abs(v[:, j]) > slow[j], np.sign(v[:, j]), 0.0)
        others = [a[:, i] for i in range(y.shape[1]) if i != j and np.any(a[:, i])]   # inertial coupling
        columns = [v[:, j], a[:, j], friction, np.ones_like(y[:, j])] + others
        load = torque[:, j] if torque is not None else None
        gravity = load is not None and np.ptp(load) > 0
        coef, resid = _least_squares(columns + ([load] if load is not None and gravity else []), y[:, j])
        if gravity:
            c, se = coef[-1]
            gravity = c > 0 and c > 3 * se
            if gravity and inertia is not None and coef[1][0] > 0:
                expected = coef[1][0] / inertia[j]
                gravity = expected / STIFFNESS_AGREEMENT <= c <= expected * STIFFNESS_AGREEMENT
            if not gravity:
                coef, resid = _least_squares(columns, y[:, j])
        time = min(max(coef[0][0], 0.0), MAX_LEAD_TIME)
        acceleration = min(max(coef[1][0], 0.0), MAX_LEAD_ACCELERATION)
        compliance = coef[-1][0] if gravity else 0.0
        fits.append(Fit(Response(time, acceleration, compliance), float(np.sqrt(np.mean(y[:, j] ** 2))),
                        resid, bool(gravity)))
    return fits


def _least_squares(columns: list[np.ndarray], y: np.ndarray) -> tuple[list[tuple[float, float]], float]:
    """Coefficients with their standard errors, and the residual RMS."""
    X = np.stack(columns, axis=1)
    scale = np.sqrt(np.mean(X * X, axis=0))
    scale[scale == 0] = 1.0
    Xs = X / scale
    coef, *_ = np.linalg.lstsq(Xs, y, rcond=None)
    r = y - Xs @ coef
    dof = max(1, y.size - X.shape[1])
    sigma2 = float(r @ r) / dof
    cov = sigma2 * np.linalg.pinv(Xs.T @ Xs)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return [(float(c / s), float(e / s)) for c, e, s in zip(coef, se, scale)], float(np.sqrt(np.mean(r * r)))


def identify(backend: Backend, limits: JointLimits, rate_hz: float, amplitude: np.ndarray, *,
             holding: Callable[[np.ndarray], np.ndarray] | None = None, inertia: np.ndarray | None = None,
             duration: float = DURATION, stop: StopFlag | None = None) -> tuple[list[Fit] | None, RunStats]:
    """Play the identification move on an opened backend and fit every joint's response.

    Returns:
        (the fits in the backend's joint order, or None if the move was stopped or failed; the run's stats).
    """
    names = [j.name for j in backend.joints]
    start = backend.read_state().position
    motion = identification_motion(names, limits, start, np.asarray(amplitude, dtype=float), duration)
    player = Player(motion, limits)
    safety = SafetyFilter(limits, start, names=names, min_dt=1.0 / rate_hz)
    recorder = Recorder()
    settings = LoopSettings(rate_hz, expected_ticks=int(rate_hz * (duration + 2)) + 16)
    stats = run(backend, Pipeline(player, safety), settings, stop=stop, telemetry=recorder)
    if stats.interrupted or stats.aborted or stats.failure is not None:
        return None, stats
    fits = fit_responses(1.0 / rate_hz, np.array(recorder.cmd), np.array(recorder.meas), holding,
                         limits.velocity, inertia)
    return fits, stats
