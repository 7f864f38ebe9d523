"""The last stage before the servos: position, velocity and acceleration limits on every command.

Whatever the desired positions do (jumps, NaN, curves beyond the limits, unreachable targets), the
command sequence ``cmd_k`` written with tick lengths ``dt_k`` satisfies, per joint,

    lower <= cmd_k <= upper,
    |v_k| <= velocity                    with v_k = (cmd_k - cmd_{k-1}) / dt_k, v_0 from rest,
    |v_k - v_{k-1}| / dt_k <= acceleration,

and a feasible desired sequence (inside the limits, its own finite differences inside the limits,
starting at rest at the starting pose) passes through unchanged, bit for bit.

The law, per joint and tick (pure Python floats: faster than numpy on a handful of joints):

1. The target d_k is the desired position clamped to the limits (NaN or ±inf: the last finite desired).
2. In the frame moving with the target (x = cmd_{k-1} - d_{k-1}), the time-optimal discrete braking law
   picks the relative step that lands on x = 0 without overshoot: the largest first step after which
   braking at full deceleration, tick by tick, stops exactly at the target (`_brake_step`). On a
   feasible target x stays 0 and the command is the target itself.
3. The resulting velocity is limited to the acceleration window [v_{k-1} ± a·dt], to ±velocity, and to
   the braking envelope of both position limits (the same discrete law with the limit as the target),
   so arriving at a limit needs no velocity step (speed toward a limit at distance D after the move is at
   most about sqrt(2·a·D), exactly: what braking tick by tick can still absorb).

The common tick — the command on the target and moving with it, a step within the velocity and
acceleration limits that no braking envelope can bind — is recognised in one cheap pass (`SafetyFilter._passes`)
and sent as the law would send it, bit for bit; anything else goes through the law above.

Ticks of varying length. The braking envelope plans the ticks after this one with a step ``h``: ``min_dt``
if given (pass the control period), else the shortest tick seen so far. Every guarantee holds for ticks
no shorter than ``h`` (a late, longer tick included). A tick shorter than ``h`` — a deadline loop follows
a late tick by a short one — keeps the position and velocity bounds; its velocity change stays within
acceleration·h (what one tick of length h may change), which as an acceleration over the short tick can
exceed the bound: it happens when such a tick comes while braking onto a position limit, where the
envelope wins over the acceleration window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Literal, Sequence

import numpy as np

from .limits import JointLimits

EventKind = Literal["position", "velocity", "acceleration", "nan"]

_TOL = 1e-9   # relative slack before a desired value counts as beyond a limit (an event)
_ACCEPT = 1e-12  # relative slack accepted on the velocity window, so boundary-feasible input passes exactly
_ROOM = 1.0 - 1e-9  # the fast path's margin on the braking room, far above rounding
_INF = math.inf


@dataclass(frozen=True)
class LimitEvent:
    """The first time a joint's desired input broke one kind of limit.

    Attributes:
        joint: joint index (robot order).
        name: the joint's name (``names`` given to the filter, else ``"joint <i>"``).
        kind: ``"position"`` (desired beyond lower/upper), ``"velocity"`` (the desired's own finite
            difference beyond the velocity limit), ``"acceleration"`` (its second difference, over the
            mean of the two ticks so uneven ticks raise no false alarm, beyond the acceleration limit)
            or ``"nan"`` (a non-finite desired value; the last finite one is held).
        value: the offending desired value, SI (position, velocity or acceleration; NaN for ``"nan"``).
        limit: the limit it broke, signed (e.g. ``-velocity`` for a too fast move downwards), SI.
        tick: index of the :meth:`SafetyFilter.apply` call, 0-based since construction.
    """

    joint: int
    name: str
    kind: EventKind
    value: float
    limit: float
    tick: int

    def describe(self, scale: float = 1.0, unit: str = "SI", when: str | None = None) -> str:
        """One line for a person: what the curve asked for and the limit it broke.

        Args:
            scale: factor from SI to the display unit (e.g. 180/π for degrees).
            unit: the position unit's name (``/s`` and ``/s²`` are appended for velocity, acceleration).
            when: e.g. ``"at 1.42 s"``; default the tick index.
        """
        when = when or f"at tick {self.tick}"
        if self.kind == "nan":
            return f"joint {self.name!r}: desired position is not a number {when}; holding"
        u = unit + {"velocity": "/s", "acceleration": "/s²"}.get(self.kind, "")
        side = "above" if self.value > self.limit else "below"
        return (f"joint {self.name!r}: desired {self.kind} {self.value * scale:.4g} {u} {side} the limit "
                f"{self.limit * scale:.4g} {u} {when}; commands limited")

    def __str__(self) -> str:
        return self.describe()


def _brake_step(dist: float, dt: float, h: float, acc: float) -> float:
    """Longest first step (length, >= 0) toward a point ``dist`` away after which one can still stop on it.

    The move is this tick's step of length v·dt followed by ticks of length h, each slowing by acc·h:
    the largest v with ``v·dt + h·Σ_{i≥1} max(v - i·acc·h, 0) <= dist``. That sum is piecewise linear in
    v with kinks at v = m·acc·h; m comes from the quadratic for the kinks, then v from its piece.
    Landing steps (m = 0) return ``dist`` itself, so the target is reached exactly.
    """
    c = dt - 0.5 * h
    m = math.floor((math.sqrt(c * c + 2.0 * dist / acc) - c) / h)
    if m <= 0:
        return dist
    step = dt * (dist + 0.5 * acc * h * h * m * (m + 1)) / (dt + h * m)
    return step if step < dist else dist


class SafetyFilter:
    """Limits a stream of desired positions to a command stream the joints can follow.

    Args:
        limits: the joints' limits, SI.
        position: the starting command, shape (n,), SI: the measured pose; the joints start at rest.
            A joint starting outside its position limits is brought inside as fast as the velocity and
            acceleration limits allow (until then its bound on that side is its own command).
        names: joint names for :class:`LimitEvent`; default ``"joint <i>"``.
        on_event: called with each new :class:`LimitEvent` as it is recorded (e.g. to print it with the
            current time and units).
        min_dt: the tick length (s) the braking envelope plans future ticks with: the control period
            (see the module docstring); default: the shortest tick seen so far.

    Attributes:
        events: the :class:`LimitEvent` log, at most one per joint and kind (kept across :meth:`reset`).
    """

    def __init__(self, limits: JointLimits, position: np.ndarray, names: Sequence[str] | None = None,
                 on_event: Callable[[LimitEvent], None] | None = None, min_dt: float | None = None):
        if min_dt is not None and not (0 < min_dt < math.inf):
            raise ValueError(f"min_dt must be a number of seconds > 0, got {min_dt!r}")
        self._min_dt = min_dt
        n = limits.n_joints
        self.limits = limits
        self.names = tuple(names) if names is not None else tuple(f"joint {j}" for j in range(n))
        if len(self.names) != n:
            raise ValueError(f"{len(self.names)} names for {n} joints")
        self.on_event = on_event
        self.events: list[LimitEvent] = []
        self._seen: set[tuple[int, str]] = set()
        self._lo = limits.lower.tolist()
        self._up = limits.upper.tolist()
        self._vmax = limits.velocity.tolist()
        self._amax = limits.acceleration.tolist()
        self._n = n
        self._out = np.empty(n)
        self._tick = 0
        self._pending: dict[int, float] = {}    # joint -> a lowered acceleration limit not in force yet
        self.reset(position)

    def reset(self, position: np.ndarray) -> None:
        """Restart from ``position`` (shape (n,), SI) at rest; the event log is kept."""
        p = np.asarray(position, dtype=float)
        if p.shape != (self._n,) or not np.all(np.isfinite(p)):
            raise ValueError(f"starting position must be finite with shape ({self._n},), got {p}")
        pl = p.tolist()
        self._p = list(pl)             # last command
        self._v = [0.0] * self._n      # last command velocity
        self._dlast = list(pl)         # last finite desired (held on NaN)
        self._d = list(pl)             # last target (clamped desired)
        self._vd = [0.0] * self._n     # last target velocity
        self._dt_seen = math.inf       # shortest tick seen
        self._dt_prev = 0.0            # previous tick length (0: none yet)
        # Effective position bounds: the limits, widened to include a start outside them.
        self._loe = [min(lo, x) for lo, x in zip(self._lo, pl)]
        self._upe = [max(up, x) for up, x in zip(self._up, pl)]
        self._outside = any(x < lo or x > up for lo, up, x in zip(self._lo, self._up, pl))
        for j, acc in getattr(self, "_pending", {}).items():
            self._amax[j] = acc
        self._pending = {}
        self._out[:] = p
        self._fast_dt = math.nan         # the tick length _fast was computed for
        self._fast: list[tuple[float, ...]] = []   # per joint: see _passes

    @property
    def settled(self) -> bool:
        """True when the command is at rest on the last target (the filter lands exactly, no chatter)."""
        return self._p == self._d and not any(self._v)

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(position, velocity) of the last command, copies of shape (n,), SI."""
        return np.array(self._p), np.array(self._v)

    def stopping_point(self) -> np.ndarray:
        """Where each joint comes to rest braking as hard as its acceleration limit allows, shape (n,), SI,
        within the position limits: ``p + v·|v| / (2·a)``."""
        return np.array([min(max(p + v * abs(v) / (2.0 * a), lo), up)
                         for p, v, a, lo, up in zip(self._p, self._v, self._amax, self._loe, self._upe)])

    def _report(self, j: int, kind: EventKind, value: float, limit: float) -> None:
        key = (j, kind)
        if key in self._seen:
            return
        self._seen.add(key)
        ev = LimitEvent(j, self.names[j], kind, value, limit, self._tick)
        self.events.append(ev)
        if self.on_event is not None:
            self.on_event(ev)

    def apply(self, desired: np.ndarray, dt: float) -> np.ndarray:
        """The command for this tick.

        Args:
            desired: desired positions, shape (n,), SI; NaN/±inf entries hold the last finite value.
            dt: time since the previous tick (s), > 0.

        Returns:
            the command, shape (n,), SI — a view of an internal buffer, overwritten by the next call
            (copy it to keep it).
        """
        if not 0.0 < dt < _INF:
            raise ValueError(f"tick length must be finite and > 0, got {dt}")
        if dt < self._dt_seen:
            self._dt_seen = dt
        inv_dt = 1.0 / dt
        dl = desired.tolist()
        if self._on_course(dl, dt, inv_dt):       # the usual tick: the command is the desired
            self._tick += 1
            out = self._out
            out[...] = desired
            return out
        h = self._min_dt if self._min_dt is not None else self._dt_seen
        inv_mid = 2.0 / (dt + (self._dt_prev or dt))  # second differences of the desired, for events
        self._dt_prev = dt
        for j in range(self._n):
            self._law(j, self._target(j, dl[j], inv_dt, inv_mid), dt, inv_dt, h)
        if self._outside:
            self._shrink_bounds()
        self._tick += 1
        out = self._out
        out[:] = self._p
        return out

    def _on_course(self, dl: list[float], dt: float, inv_dt: float) -> bool:
        """The law's common case, decided in one cheap pass before steps 1-3: if every joint's desired value
        in ``dl`` is a step the law sends unchanged, take them as this tick's command and return True; else
        change nothing and return False.

        It is when the last command sits on the last target and moves with it (step 2 is the identity), this
        tick is as long as the last one, and per joint: the desired is within the position limits, its
        velocity within ±velocity and the velocity's change within acceleration·dt (the window of step 3
        without its slack: no event either), and the braking envelope of the limit it moves toward cannot
        bind. That is so when the last command is farther than ``far`` from both limits, or when the
        distance ``room`` to that limit is at least ``u·dt + u²/(2·acceleration)`` at the speed ``u``: braking
        in ticks of any length h after this one covers ``h·Σ_{i≥1} max(u − i·acceleration·h, 0)``, at most
        ``u²/(2·acceleration)``. Steps 1-3 would then give the same command, bit for bit.
        """
        P, V = self._p, self._v
        if self._outside or dt != self._dt_prev or P != self._d or V != self._vd:
            return False
        if dt != self._fast_dt:
            self._course_bounds(dt)
        vel = []
        for d, p, v, (lo, up, lo_far, up_far, vmax, adt, half_inv_a) in zip(dl, P, V, self._fast):
            vn = (d - p) * inv_dt
            if not (-vmax <= vn <= vmax and -adt <= vn - v <= adt):
                return False
            # Farther than ``far`` from both limits a step within ±velocity stays inside them.
            if not lo_far <= p <= up_far:   # near a limit: inside it, and can it still brake for the one ahead?
                if not lo <= d <= up:
                    return False
                u, room = (vn, up - p) if vn > 0.0 else (-vn, p - lo)
                if u * (dt + u * half_inv_a) > room * _ROOM:
                    return False
            vel.append(vn)
        self._p, self._d, self._dlast = dl, dl[:], dl[:]
        self._v, self._vd = vel, vel[:]
        return True

    def _course_bounds(self, dt: float) -> None:
        """For ticks of ``dt`` s, per joint: the bounds :meth:`_on_course` checks against."""
        self._fast_dt = dt
        self._fast = []
        for lo, up, vmax, amax in zip(self._lo, self._up, self._vmax, self._amax):
            adt = amax * dt
            reach = vmax + adt  # the same bound as in _law
            far = reach * dt + reach * reach / (2.0 * amax)
            self._fast.append((lo, up, lo + far, up - far, vmax, adt, 0.5 / amax))

    def _target(self, j: int, d: float, inv_dt: float, inv_mid: float) -> float:
        """Step 1 for joint j: the desired ``d`` held when not finite and clamped to the limits, each limit
        it breaks reported (rounding on a key that sits on a limit is not an event)."""
        if d - d != 0.0:  # NaN or ±inf
            self._report(j, "nan", math.nan, math.nan)
            d = self._dlast[j]
        else:
            self._dlast[j] = d
        lo, up, vmax, amax = self._lo[j], self._up[j], self._vmax[j], self._amax[j]
        if d > up:
            if d - up > _TOL * (1.0 + abs(up)):
                self._report(j, "position", d, up)
            d = up
        elif d < lo:
            if lo - d > _TOL * (1.0 + abs(lo)):
                self._report(j, "position", d, lo)
            d = lo
        vd = (d - self._d[j]) * inv_dt
        ad = (vd - self._vd[j]) * inv_mid
        if abs(vd) > vmax * (1 + _TOL):
            self._report(j, "velocity", vd, math.copysign(vmax, vd))
        if abs(ad) > amax * (1 + _TOL):
            self._report(j, "acceleration", ad, math.copysign(amax, ad))
        self._vd[j] = vd
        return d

    def _law(self, j: int, d: float, dt: float, inv_dt: float, h: float) -> None:
        """Steps 2 and 3 for joint j towards the target ``d`` (already clamped): this tick's command."""
        p, v, vmax, amax = self._p[j], self._v[j], self._vmax[j], self._amax[j]
        # 2. Time-optimal approach to the target, in the target's moving frame.
        x = p - self._d[j]
        if x == 0.0:
            pn = d
        elif x > 0.0:
            pn = d + (x - _brake_step(x, dt, h, amax))
        else:
            pn = d + (x + _brake_step(-x, dt, h, amax))
        vn = (pn - p) * inv_dt
        # 3. The velocity window: acceleration, velocity, braking envelopes of both limits.
        adt = amax * dt
        vhi = v + adt
        vlo = v - adt
        if vhi > vmax:      # faster than a lowered limit (set_limits): brake at the acceleration limit
            vhi = vmax if vlo <= vmax else vlo
        if vlo < -vmax:
            vlo = -vmax if vhi >= -vmax else vhi
        reach = (vmax if vmax >= abs(v) else abs(v)) + adt  # beyond this braking distance the envelope
        far = reach * dt + reach * reach / (2.0 * amax)      # cannot bind
        lo_e, up_e = self._loe[j], self._upe[j]
        env_hi = env_lo = math.inf
        if up_e - p < far:
            env_hi = _brake_step(up_e - p, dt, h, amax) * inv_dt
            vhi = min(vhi, env_hi)
        if p - lo_e < far:
            env_lo = _brake_step(p - lo_e, dt, h, amax) * inv_dt
            vlo = max(vlo, -env_lo)
        slack = _ACCEPT * vmax
        if not (vlo - slack <= vn <= vhi + slack):
            vn = vhi if vn > vhi else vlo
            vn = min(max(vn, -env_lo), env_hi)   # the envelope wins over the acceleration window
            pn = p + vn * dt
        pn = min(max(pn, lo_e), up_e)
        self._v[j] = (pn - p) * inv_dt
        self._p[j] = pn
        self._d[j] = d

    def _stop_points(self, j: int, h: float, acc: float | None = None) -> tuple[float, float]:
        """Joint j's command and where it comes to rest braking at ``acc`` (default its acceleration limit),
        with two ticks of margin, as (lowest, highest) of the two."""
        p, v = self._p[j], self._v[j]
        if v == 0.0:
            return p, p
        stop = p + v * abs(v) / (2.0 * (self._amax[j] if acc is None else acc)) + 2.0 * v * h
        return (stop, p) if v < 0.0 else (p, stop)

    def _shrink_bounds(self) -> None:
        """Narrow the widened bounds of joints outside their limits (a start outside them, or limits changed by
        :meth:`set_limits`) to where each command can still stop: the command itself when at rest or moving
        inwards, else its braking point ahead, never wider than before; back to the limits once inside."""
        wide = False
        h = self._step_h()
        for j, acc in list(self._pending.items()):       # lowered acceleration limits waiting to take over
            low, high = self._stop_points(j, h, acc)
            if self._loe[j] <= low and high <= self._upe[j]:
                self._amax[j] = acc
                del self._pending[j]
        for j in range(self._n):
            lo, up = self._lo[j], self._up[j]
            if self._loe[j] < lo or self._upe[j] > up:
                low, high = self._stop_points(j, h)
                b = low if low < lo else lo
                if b > self._loe[j]:
                    self._loe[j] = b
                b = high if high > up else up
                if b < self._upe[j]:
                    self._upe[j] = b
                wide = wide or self._loe[j] < lo or self._upe[j] > up
        self._outside = wide or bool(self._pending)
        self._fast_dt = math.nan        # an acceleration limit may have changed: the fast path's bounds too

    def set_limits(self, limits: JointLimits) -> None:
        """Enforce ``limits`` (SI, same joints) from the next :meth:`apply` on, without a step.

        The command never jumps: a joint faster than a lowered velocity limit brakes at its acceleration
        limit until it is within it. New position limits that exclude the command, or that it can no longer
        stop before, bring it inside as fast as the new velocity and acceleration limits allow (its bound on
        that side is where it can still stop, narrowing tick by tick, as for a start outside the limits). A
        lowered acceleration limit applies once the joint can stop under it before its (unchanged) position
        limits: at once, unless it is braking onto one. Warnings for a joint whose limits changed are given
        again (one per kind) if its input breaks them.
        """
        if limits.n_joints != self._n:
            raise ValueError(f"limits are for {limits.n_joints} joints, the filter has {self._n}")
        old = (self._lo, self._up, self._vmax, self._amax)
        h = self._step_h()
        self.limits = limits
        self._lo = limits.lower.tolist()
        self._up = limits.upper.tolist()
        self._vmax = limits.velocity.tolist()
        self._amax = limits.acceleration.tolist()
        self._pending = {}
        for j in range(self._n):
            if any(o[j] != n[j] for o, n in zip(old, (self._lo, self._up, self._vmax, self._amax))):
                self._seen = {key for key in self._seen if key[0] != j}
            # The last target within the new limits (its jump is not the input's).
            self._d[j] = min(max(self._d[j], self._lo[j]), self._up[j])
            low, high = self._stop_points(j, h)
            if old[0][j] != self._lo[j] or old[1][j] != self._up[j]:
                self._loe[j] = min(self._lo[j], low)
                self._upe[j] = max(self._up[j], high)
            else:
                self._loe[j], self._upe[j] = min(self._lo[j], self._loe[j]), max(self._up[j], self._upe[j])
                if low < self._loe[j] or high > self._upe[j]:     # braking onto a limit: not yet
                    self._pending[j] = self._amax[j]
                    self._amax[j] = old[3][j]
        self._outside = True
        self._shrink_bounds()

    def _step_h(self) -> float:
        """The tick length future ticks are planned with (0 before the first tick without ``min_dt``)."""
        return self._min_dt if self._min_dt is not None else (self._dt_seen if self._dt_seen < math.inf else 0.0)
