"""Planned transitions of playback: the blend-in, the loop joins, and the slow-in/slow-out of a motion
whose ends move.

A transition is one quintic Hermite segment (all joints together) from (p0, v0, a0) to (p1, v1, a1),
as short as possible while its exact velocity and acceleration extrema stay within a fraction of the
limits. The blend-in is a transition from the measured pose at rest to the motion's first pose at rest:
a rest-to-rest quintic moves every joint monotonically, so it never swings away from where it goes.

A motion that starts (or ends) moving is entered (left) by a :class:`Warp` of the playback clock instead:
the animation's own path, played with a clock rate rising from 0 to 1 (falling from 1 to 0), so the joints
start (stop) at rest, never leave the positions the animation passes through, and arrive at the last key
exactly. :func:`plan_playback` plans the warps and the loop join once for a motion; the player and the
feasibility check use the same plan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Literal

import numpy as np

from servotween.controller.document.motion import BoundMotion
from servotween.interp import PPoly
from servotween.interp.hermite import quintic_coefficients

MIN_DURATION = 0.05   # s: the shortest transition planned
MAX_DURATION = 60.0   # s: the search gives up beyond this and takes the least violating duration tried
SHORTEST = 2e-3      # a planned duration is at most this fraction longer than the shortest feasible one
STATE_TOL = 1e-9      # SI: states closer than this (in every component) need no transition


def same_state(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...], tol: float = STATE_TOL) -> bool:
    """Whether two (position, velocity, acceleration) states agree within ``tol`` everywhere."""
    return all(np.all(np.abs(x - y) <= tol) for x, y in zip(a, b))


def plan_transition(start: tuple[np.ndarray, np.ndarray, np.ndarray],
                    end: tuple[np.ndarray, np.ndarray, np.ndarray],
                    velocity: np.ndarray, acceleration: np.ndarray,
                    fraction: float = 0.9) -> PPoly | None:
    """The shortest quintic transition within ``fraction`` of the limits, or None if already there.

    Args:
        start, end: (position, velocity, acceleration), each shape (n,), SI.
        velocity, acceleration: limits, shape (n,), SI per s and per s².
        fraction: share of the limits the transition may use.

    Returns:
        a degree-5 PPoly over [0, T] with n channels, T >= MIN_DURATION; None when ``start`` and ``end``
        are the same state. A joint whose end states themselves exceed the bound is held to its
        end states' magnitude instead (the transition is then no worse than the motion it joins). The
        duration starts from the minimum-jerk estimate (exact for rest-to-rest); otherwise it is bracketed
        and found by regula falsi to within SHORTEST of the bound (the extrema are exact, from the
        derivative's roots).
    """
    if same_state(start, end):
        return None
    p0, v0, a0 = (np.asarray(x, dtype=float) for x in start)
    p1, v1, a1 = (np.asarray(x, dtype=float) for x in end)
    vb = np.maximum(fraction * np.asarray(velocity, dtype=float), np.maximum(np.abs(v0), np.abs(v1)))
    ab = np.maximum(fraction * np.asarray(acceleration, dtype=float), np.maximum(np.abs(a0), np.abs(a1)))
    y, v, a = np.stack([p0, p1]), np.stack([v0, v1]), np.stack([a0, a1])

    def curve(T: float) -> PPoly:
        x = np.array([0.0, T])
        return PPoly.trusted(quintic_coefficients(x, y, v, a), x)

    def ratio(T: float) -> float:
        """Worst velocity or acceleration of the transition of duration T, as a fraction of its bound."""
        c = curve(T)
        ve = c.derivative(1).extrema()
        ae = c.derivative(2).extrema()
        rv = np.maximum(np.abs(ve.min), np.abs(ve.max)) / vb
        ra = np.maximum(np.abs(ae.min), np.abs(ae.max)) / ab
        return float(max(rv.max(), ra.max()))

    # Rest-to-rest the quintic is minimum-jerk: peak speed 1.875·Δ/T, peak acceleration 5.7735·Δ/T², so
    # this T is exact then, and a good start otherwise.
    dist = np.abs(p1 - p0)
    T = max(MIN_DURATION, float(np.max(np.maximum(1.875 * dist / vb, np.sqrt(5.7735 * dist / ab)))) * (1 + 1e-9))
    r = ratio(T)
    if r <= 1.0 and (r >= 1.0 - SHORTEST or T == MIN_DURATION):
        return curve(T)
    # Bracket the bound between an infeasible (lo) and a feasible (hi) duration.
    if r <= 1.0:
        hi = (T, r)
        lo = None
        while lo is None:
            T = max(MIN_DURATION, T / 2.0)
            r = ratio(T)
            if r > 1.0:
                lo = (T, r)
            elif T == MIN_DURATION:
                return curve(T)
            else:
                hi = (T, r)
    else:
        lo = (T, r)
        best = (r, T)
        while r > 1.0:
            if T >= MAX_DURATION:
                return curve(best[1])
            T = min(MAX_DURATION, 2.0 * T)
            r = ratio(T)
            best = min(best, (r, T))
            if r > 1.0:
                lo = (T, r)
        hi = (T, r)
    # The worst ratio falls about as a power of T: regula falsi on (log T, log r) converges in a few steps;
    # each new point stays inside the middle 80 % of the bracket so the bracket always shrinks.
    while hi[0] - lo[0] > SHORTEST * hi[0]:
        (tl, rl), (th, rh) = lo, hi
        xl, xh = np.log(tl), np.log(th)
        yl, yh = np.log(rl), np.log(max(rh, 1e-300))
        x = xl + (np.log(1.0 - SHORTEST / 2) - yl) * (xh - xl) / (yh - yl) if yh != yl else 0.5 * (xl + xh)
        x = min(max(x, xl + 0.1 * (xh - xl)), xh - 0.1 * (xh - xl))
        T = float(np.exp(x))
        r = ratio(T)
        if r <= 1.0:
            hi = (T, r)
            if r >= 1.0 - SHORTEST:
                break
        else:
            lo = (T, r)
    return curve(hi[0])


# ------------------------------------------------------------------------------------------ clock warps

WARP_SAMPLES = 129
"""Playback-time samples per warp on which its acceleration is checked while planning."""
MAX_WARP = 20.0
"""s: the longest warp planned (a motion far beyond its limits near an end is not slowed further)."""


@dataclass(frozen=True)
class Warp:
    """A slow-in (``in``) or slow-out (``out``) of the playback clock over one end of the motion.

    Over the playback time u ∈ [0, duration] (x = u/duration) the animation time is τ(u) with rate
    w = dτ/du = peak·(3x² − 2x³) (``in``) or peak·(1 − 3x² + 2x³) (``out``): the joints follow the
    animation's path with velocity q'(τ)·w and acceleration q''(τ)·w² + q'(τ)·w', at rest where w = 0.

    Attributes:
        kind: ``in`` (at the first key) or ``out`` (at the last key).
        start: animation time (s) where the warp begins (``in``: the first key).
        duration: playback time it takes (s).
        peak: the clock rate where the warp meets the rest of the motion (1 unless the motion is too
            short for both warps at full rate; then ``in`` ends and ``out`` starts at the same rate).
    """

    kind: Literal["in", "out"]
    start: float
    duration: float
    peak: float = 1.0

    @property
    def cover(self) -> float:
        """Animation time (s) the warp covers: peak·duration/2."""
        return 0.5 * self.peak * self.duration

    @property
    def end(self) -> float:
        """Animation time (s) where the warp ends."""
        return self.start + self.cover

    def tau(self, u):
        """Animation time (s) at playback time ``u`` (scalar or array, clipped to [0, duration])."""
        x = np.clip(np.asarray(u, dtype=float) / self.duration, 0.0, 1.0)
        x3 = x * x * x
        shape = x3 - 0.5 * x3 * x if self.kind == "in" else x - x3 + 0.5 * x3 * x
        return self.start + self.peak * self.duration * shape

    def tau_at(self, u: float) -> float:
        """:meth:`tau` for one time, in plain floats (per tick)."""
        x = min(max(u / self.duration, 0.0), 1.0)
        x3 = x * x * x
        shape = x3 - 0.5 * x3 * x if self.kind == "in" else x - x3 + 0.5 * x3 * x
        return self.start + self.peak * self.duration * shape

    def rate(self, u) -> tuple[np.ndarray, np.ndarray]:
        """(w, dw/du) at playback times ``u``: the clock rate and its slope (1/s)."""
        x = np.clip(np.asarray(u, dtype=float) / self.duration, 0.0, 1.0)
        rise = 3 * x * x - 2 * x * x * x
        slope = 6 * x * (1 - x) / self.duration
        if self.kind == "in":
            return self.peak * rise, self.peak * slope
        return self.peak * (1 - rise), -self.peak * slope

    def states(self, motion: BoundMotion, u) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(τ, position, velocity, acceleration) of the warped motion at playback times ``u`` (shape (m,)):
        τ shape (m,), the rest (m, n), SI."""
        tau = self.tau(u)
        w, dw = self.rate(u)
        q, qd, qdd = motion.states(tau)
        return tau, q, qd * w[:, None], qdd * (w * w)[:, None] + qd * dw[:, None]


def plan_warp(motion: BoundMotion, kind: Literal["in", "out"], velocity: np.ndarray,
              acceleration: np.ndarray, fraction: float = 0.9, max_cover: float = math.inf) -> Warp | None:
    """The shortest warp at the motion's first (``in``) or last (``out``) key whose acceleration stays within
    ``fraction`` of the limits, or None when the motion is at rest there.

    Args:
        motion: the motion (SI).
        velocity, acceleration: limits, shape (n,), SI (the warp never raises a velocity above the motion's
            own, so only the acceleration limit shapes it).
        max_cover: the most animation time the warp may cover (the motion's duration, or less).

    A joint whose own acceleration near that end already exceeds the bound is held to its own magnitude
    instead (the warp is then no worse than the motion), and one whose speed at the key exceeds its velocity
    limit k times may use k times the bound; the warp is at most :data:`MAX_WARP` s (and covers
    at most ``max_cover``); if no duration up to that meets the bound, the least violating one is taken.
    Accelerations are checked on :data:`WARP_SAMPLES` samples.
    """
    t0, t1 = motion.span
    edge = t0 if kind == "in" else t1
    _, v_edge, _ = motion.states(np.array([edge]))
    if np.all(np.abs(v_edge) <= STATE_TOL):
        return None
    # A joint leaving the key faster than its velocity limit may ramp that much harder: its warp is no longer
    # than one at the velocity limit would be (the motion is beyond its limits anyway; the filter limits it).
    excess = np.maximum(1.0, np.abs(v_edge[0]) / np.asarray(velocity, dtype=float))
    ab0 = fraction * np.asarray(acceleration, dtype=float) * excess
    longest = max(MIN_DURATION, min(MAX_WARP, 2.0 * max_cover))
    u = np.linspace(0.0, 1.0, WARP_SAMPLES)

    def warp(T: float) -> Warp:
        return Warp(kind, t0 if kind == "in" else t1 - 0.5 * T, T)

    def ratio(T: float) -> float:
        w = warp(T)
        _, _, qd, qdd = w.states(motion, u * T)
        own = np.abs(motion.states(w.tau(u * T))[2]).max(axis=0)
        ab = np.maximum(ab0, own)
        return float((np.abs(qdd) / ab).max())

    # The clock's own term q'·w' peaks at 1.5·|q'|/T: the shortest duration that term alone allows.
    T = min(longest, max(MIN_DURATION, float(np.max(1.5 * np.abs(v_edge[0]) / np.maximum(ab0, 1e-300)))))
    r = ratio(T)
    best = (r, T)
    lo = None
    while r > 1.0 and T < longest:
        lo = T
        T = min(longest, 2.0 * T)
        r = ratio(T)
        best = min(best, (r, T))
    if r > 1.0:
        return warp(best[1])
    hi = T
    if lo is None:
        return warp(hi)
    while hi - lo > SHORTEST * hi:
        mid = 0.5 * (lo + hi)
        if ratio(mid) <= 1.0:
            hi = mid
        else:
            lo = mid
    return warp(hi)


@dataclass(frozen=True)
class PlaybackPlan:
    """What playback adds to a motion, whatever the measured start pose.

    Attributes:
        ease_in: the warp at the first key when the motion starts moving (first loop only), else None.
        ease_out: the warp at the last key when the motion ends moving (last loop only), else None.
        join: the quintic from the last key's state to the first key's when looping and they differ.
    """

    ease_in: Warp | None
    ease_out: Warp | None
    join: PPoly | None


def plan_playback(motion: BoundMotion, velocity: np.ndarray, acceleration: np.ndarray, loops: int = 1,
                  fraction: float = 0.9) -> PlaybackPlan:
    """The warps and the loop join of playing ``motion`` ``loops`` times (0: until stopped).

    ``velocity`` and ``acceleration`` are the limits at the playback speed (divided by s and s²).
    Playing once, a motion too short for both warps at full clock rate gets both at a lower peak, so the
    clock slows in and out again without reaching rate 1. Looping, each warp covers at most one pass.
    """
    t0, t1 = motion.span
    dur = t1 - t0
    if dur <= 0:
        return PlaybackPlan(None, None, None)
    ease_in = plan_warp(motion, "in", velocity, acceleration, fraction, dur)
    ease_out = plan_warp(motion, "out", velocity, acceleration, fraction, dur) if loops != 0 else None
    join = None
    if loops != 1:
        join = plan_transition(motion.state(t1), motion.state(t0), velocity, acceleration, fraction)
    if loops == 1 and ease_in is not None and ease_out is not None and ease_in.cover + ease_out.cover > dur:
        peak = dur / (ease_in.cover + ease_out.cover)
        ease_in = Warp("in", t0, ease_in.duration, peak)
        ease_out = Warp("out", ease_in.end, ease_out.duration, peak)
    return PlaybackPlan(ease_in, ease_out, join)


# ----------------------------------------------------------------------------- onto a moving motion
State = tuple[np.ndarray, np.ndarray, np.ndarray]
RETARGET_MAX = 10.0   # s of τ: the retarget search gives up beyond this and takes the least violating duration
RETARGET_SHORTEST = 0.02   # a retarget is at most this fraction longer than the shortest feasible one found


def plan_retarget(start: State, target: Callable[[float], State], velocity: np.ndarray,
                  acceleration: np.ndarray, fraction: float = 0.9) -> tuple[PPoly | None, float]:
    """The shortest quintic from ``start`` onto ``target`` that stays within ``fraction`` of the limits.

    How an edited animation takes over while playing: the player is at animation time τ₀ in state (p, v, a);
    the new motion is q(τ). The transition is one quintic over [0, T] from (p, v, a) to (q, q̇, q̈) at τ₀ + T,
    so the animation's clock keeps running through it and the motion is met where it is by then, with
    matching velocity and acceleration. T is the shortest duration found (doubling from
    :data:`MIN_DURATION`, then bisection to :data:`RETARGET_SHORTEST`) whose exact velocity and acceleration
    extrema stay within ``fraction`` of the limits, or of the end states' own magnitudes where those are
    larger (as for :func:`plan_transition`). Times and derivatives are in playback time.

    Args:
        start: (position, velocity, acceleration) now, each shape (n,), SI per unit of τ.
        target: τ offset from now (s) -> the state the new motion has then (same shapes).
        velocity, acceleration: limits, shape (n,), SI per s and per s² of τ (divide by the speed as the
            player does).

    Returns:
        (curve over [0, T], T); (None, 0.0) when ``start`` already is the target's state now (within
        :data:`STATE_TOL`).
    """
    p0, v0, a0 = (np.asarray(x, dtype=float) for x in start)
    if same_state((p0, v0, a0), target(0.0), STATE_TOL):
        return None, 0.0
    vlim = fraction * np.asarray(velocity, dtype=float)
    alim = fraction * np.asarray(acceleration, dtype=float)

    def curve(T: float) -> PPoly:
        p1, v1, a1 = target(T)
        x = np.array([0.0, T])
        return PPoly.trusted(quintic_coefficients(x, np.stack([p0, p1]), np.stack([v0, v1]), np.stack([a0, a1])), x)

    def ratio(T: float) -> float:
        c = curve(T)
        _, v1, a1 = target(T)
        vb = np.maximum(vlim, np.maximum(np.abs(v0), np.abs(v1)))
        ab = np.maximum(alim, np.maximum(np.abs(a0), np.abs(a1)))
        ve = c.derivative(1).extrema()
        ae = c.derivative(2).extrema()
        rv = np.maximum(np.abs(ve.min), np.abs(ve.max)) / vb
        ra = np.maximum(np.abs(ae.min), np.abs(ae.max)) / ab
        return float(max(rv.max(), ra.max()))

    T = MIN_DURATION
    r = ratio(T)
    best = (r, T)
    lo = None
    while r > 1.0:
        if T >= RETARGET_MAX:
            T = best[1]
            return curve(T), T
        lo = T
        T = min(RETARGET_MAX, 2.0 * T)
        r = ratio(T)
        best = min(best, (r, T))
    hi = T
    if lo is not None:                      # bisect between an infeasible and a feasible duration
        while hi - lo > RETARGET_SHORTEST * hi:
            mid = 0.5 * (lo + hi)
            if ratio(mid) <= 1.0:
                hi = mid
            else:
                lo = mid
    return curve(hi), hi
