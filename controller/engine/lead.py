"""Lag compensation: the command leads the target by each joint's identified response.

A position servo follows its goal late. Per joint the response is modelled by the goal ``u`` it needs for
its position to be ``q`` (SI, the moving joint's inverse dynamics, linearised):

    u = q + time·q̇ + acceleration·q̈ + compliance·τ_hold(q)

``time`` (s) is the lag of a first-order servo (damping over stiffness), ``acceleration`` (s²) the inertia
over stiffness, ``compliance`` (rad per N·m, m per N) the static sag per unit of the torque that holds the
pose against gravity (``τ_hold``, from the robot's model). See :class:`Response`.

How the command is formed. The player and the safety filter run ``horizon`` ticks ahead of the *target*
(where the animation, after speed, blend-in and filter, says the joint should be at a tick): the target of
tick k and the next ``horizon`` targets are known when tick k writes its command. The run starts with
``horizon`` ticks whose target is the pose at torque-on, so the command can start moving ahead of it. The
command is a weighted mean of nearby targets (a kernel over ticks k−past … k+horizon, weights >= 0 summing
to 1) whose mean lies ``time + period/2`` ahead of t_k and whose variance is ``2·acceleration − time²``: to
second order in the motion's frequency that is the response's inverse evaluated at the middle of the tick
the command is held for (``f(t + s)`` averaged over the kernel is ``f + E[s]·ḟ + E[s²]/2·f̈ + …``). The
gravity term is added, then the command passes a final :class:`~.safety.SafetyFilter` on the same limits.

Why this respects the limits. Any non-negative kernel summing to 1 maps a sequence inside the position
limits whose finite differences are within the velocity and acceleration limits to a sequence that is too
(every bound is convex and the same at every tick), so the led command of a filtered target is feasible by
construction at a steady control rate; the final filter changes it only where the gravity term (or a tick of
uneven length) would take it past a limit, and what is sent never breaks one. On the usual tick (a led command within
the limits with room to brake) that filter's fast path passes it through.

A servo with an integral term (``integral`` = ki / kp > 0) sums goal − position, and the lead is part of the
goal: its integral would wind up on the lead and push the joint back. The lead sums what it adds (command −
target, over each tick, the target at the tick's middle) and takes ``integral`` × that sum off the command, so
the servo's integral acts on the joint's real error only (the gravity term's share included, which the
integral takes over as it grows). At rest on a constant window the share is let go once below
:data:`INTEGRAL_SNAP`; until then the lead is not :attr:`Lead.settled`.

Responses can change while running (:meth:`Lead.set_responses`): blended in over a short time, inside the
look-ahead the run started with.

A joint whose variance cannot be matched (a first-order servo: ``2·acceleration < time²``) gets the narrowest
kernel with the right mean (a single time shift, linearly interpolated between ticks).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from servotween.controller.terms import MAX_LEAD_ACCELERATION, MAX_LEAD_TIME

from .limits import JointLimits
from .safety import SafetyFilter


INTEGRAL_SNAP = 1e-5
"""rad (m for a slide joint): at rest, the integral's correction (see :class:`Lead`) below this is let go."""


@dataclass(frozen=True)
class Response:
    """How one joint follows its goal (see the module docstring for the model).

    Attributes:
        time: lag time (s), in [0, MAX_LEAD_TIME]: damping / stiffness.
        acceleration: acceleration coefficient (s²), in [0, MAX_LEAD_ACCELERATION]: inertia / stiffness.
        compliance: static sag per unit of holding torque, rad/(N·m) (m/N for a slide joint), >= 0:
            1 / stiffness.
        integral: 1/s, >= 0: the servo's integral gain over its stiffness (ki / kp), for a servo with an
            integral term (an I gain); 0 without one. See :class:`Lead`.
    """

    time: float = 0.0
    acceleration: float = 0.0
    compliance: float = 0.0
    integral: float = 0.0

    def __post_init__(self):
        for name, top in (("time", MAX_LEAD_TIME), ("acceleration", MAX_LEAD_ACCELERATION),
                          ("compliance", math.inf), ("integral", math.inf)):
            x = getattr(self, name)
            if not (isinstance(x, (int, float)) and 0.0 <= x <= top and math.isfinite(x)):
                raise ValueError(f"response {name} must be a finite number in [0, {top:g}], got {x!r}")


def kernel(response: Response, period: float) -> dict[int, float]:
    """The lead kernel of one joint: tick offset (0 = this tick, negative = past) -> weight.

    Weights are >= 0 and sum to 1; their mean is ``(time + period/2) / period`` ticks and their variance
    ``(2·acceleration − time²) / period²`` ticks², or the least a kernel with that mean can have (the
    fractional part's linear interpolation) when that is smaller. Two points ``mean ± s`` (equal weights),
    each linearly interpolated between the ticks around it; ``s`` is solved so the variance is exact.
    """
    if not (period > 0 and math.isfinite(period)):
        raise ValueError(f"period must be a finite number of seconds > 0, got {period!r}")
    mean = response.time / period + 0.5
    var = max(2.0 * response.acceleration - response.time ** 2, 0.0) / period ** 2

    def interp_var(x: float) -> float:
        f = x - math.floor(x)
        return f * (1.0 - f)

    def total(s: float) -> float:
        return s * s + 0.5 * (interp_var(mean - s) + interp_var(mean + s))

    s = 0.0
    if var > total(0.0):
        lo, hi = 0.0, math.sqrt(var)          # total(hi) >= var >= ... > total(lo): a root between
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            if total(mid) < var:
                lo = mid
            else:
                hi = mid
        s = 0.5 * (lo + hi)
    weights: dict[int, float] = {}
    points = (mean,) if s == 0.0 else (mean - s, mean + s)
    for x in points:
        i = math.floor(x)
        f = x - i
        for tap, w in ((i, 1.0 - f), (i + 1, f)):
            if w > 0.0:
                weights[tap] = weights.get(tap, 0.0) + w / len(points)
    return weights


class Lead:
    """Forms the commands of n joints from their targets, ``horizon`` ticks ahead of the clock.

    Use: :meth:`reset` at torque-on, then each tick :meth:`step` with the newest target (the filter's output
    of that tick, ``horizon`` ticks ahead), after :meth:`skip` with those of deadlines no tick ran for; the
    tick's own target is :attr:`target`.

    Args:
        responses: per joint, its :class:`Response`, or None for a joint that is not led (its command is
            its target).
        period: the control period (s) the kernels are built for.
        limits: the limits the final filter keeps the commands within (the robot's, SI).
        holding: position (n,) SI -> the torque/force (n,) that holds that pose at rest (gravity), for
            joints with a compliance; None: no gravity term.
        remodel: () -> (the responses as they are now, the joints whose servo restarted its integral) after
            the servos' gains changed, for :meth:`remodel`; None: the responses are fixed.
    """

    def __init__(self, responses: Sequence[Response | None], period: float, limits: JointLimits,
                 holding: Callable[[np.ndarray], np.ndarray] | None = None,
                 remodel: Callable[[], tuple[Sequence[Response | None], Sequence[int]]] | None = None):
        n = limits.n_joints
        if len(responses) != n:
            raise ValueError(f"{len(responses)} responses for {n} joints")
        kernels = [kernel(r, period) if r is not None else {0: 1.0} for r in responses]
        self.past = max(0, -min(min(k) for k in kernels))
        self.horizon = max(0, max(max(k) for k in kernels))
        self.period = float(period)
        self.responses = tuple(responses)
        size = self.past + self.horizon + 1
        self._size = size
        self._n = n
        # The kernels as one matrix over the window of the last `size` targets, flattened oldest first:
        # command = matrix @ window (mostly zeros; a few hundred multiply-adds).
        self._matrix, self.cut = self._matrix_of(kernels)
        """Whether a kernel set by :meth:`set_responses` was cut to the look-ahead (it leads less)."""
        self._remodel = remodel
        self._holding_of = holding
        # (old matrix, old compliance, whether any old compliance is > 0, ticks left, of)
        self._blend: tuple[np.ndarray, np.ndarray, bool, int, int] | None = None
        self._old_raw = np.empty(n)
        self._old_sag = np.empty(n)
        # A ring of 2·size rows, each target written twice, so the window is always the contiguous rows
        # head+1 … head+size.
        self._ring = np.zeros((2 * size, n))
        flat = self._ring.reshape(-1)
        # For each head position: the window (flattened) and this tick's target, as views made once.
        self._windows = [flat[(h + 1) * n:(h + 1 + size) * n] for h in range(size)]
        self._targets = [self._ring[h + 1 + self.past] for h in range(size)]
        self._head = size - 1
        self._raw = np.empty(n)
        self._target = self._ring[0]
        compliance = np.array([r.compliance if r is not None else 0.0 for r in responses])
        self._compliance = compliance
        self._holding = holding if holding is not None and np.any(compliance > 0) else None
        self._rate = np.array([r.integral if r is not None else 0.0 for r in responses])
        self._integrating = (self._rate > 0).astype(float)     # 1 where a joint has an integral, else 0
        self._integral = bool(self._rate.any())
        self._sum = np.zeros(n)          # ∫(command − target) dt of each joint with an integral (rad·s or m·s)
        self._correction = np.empty(n)
        self._added = np.empty(n)        # scratch: what the lead added over a tick, times dt
        self.clamp = SafetyFilter(limits, np.zeros(n), min_dt=period)
        """The final filter on what is sent (its events say where the lead met a limit)."""

    def _matrix_of(self, kernels: Sequence[dict[int, float]]) -> tuple[np.ndarray, bool]:
        """The kernels as the window's matrix, and whether any had to be cut to the window (its weight beyond
        the window moved to the window's end: a shorter lead)."""
        n, past, horizon = self._n, self.past, self.horizon
        matrix = np.zeros((n, self._size * n))
        cut = False
        for j, k in enumerate(kernels):
            for tap, w in k.items():
                at = min(max(tap, -past), horizon)
                cut = cut or at != tap
                matrix[j, (at + past) * n + j] += w
        return matrix, cut

    def _fitting(self, response: Response) -> dict[int, float]:
        """The kernel of ``response``, or, when it reaches outside the window, the widest one with the same mean
        that does not (the acceleration term the window leaves room for)."""
        def fits(k: dict[int, float]) -> bool:
            return -self.past <= min(k) and max(k) <= self.horizon

        k = kernel(response, self.period)
        if fits(k):
            return k
        lo, hi = 0.5 * response.time ** 2, response.acceleration     # variance 0 ... the response's own
        narrow = kernel(dataclasses.replace(response, acceleration=min(lo, hi)), self.period)
        if not fits(narrow):
            return k                                   # the mean itself is beyond the window: cut to it
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if fits(kernel(dataclasses.replace(response, acceleration=mid), self.period)):
                lo = mid
            else:
                hi = mid
        return kernel(dataclasses.replace(response, acceleration=lo), self.period)

    def set_responses(self, responses: Sequence[Response | None], blend: float = 0.5,
                      restarted: Sequence[int] = ()) -> bool:
        """Lead by new responses from now on, blended from the old ones over ``blend`` s (a mean of the two
        commands whose weight moves linearly, so the command has no step). The look-ahead stays the one the run
        started with: a kernel that reaches outside it keeps its mean with less spread (a smaller acceleration
        term), and one whose mean is beyond it is cut to it (it then leads less than its response says;
        :attr:`cut`). A change while a blend is still in progress blends from the mix of the last command.
        ``restarted``: the joints whose servo restarted its integral (its integral gain changed); theirs here
        restarts too.

        Returns:
            whether every new kernel's mean fits the look-ahead (not :attr:`cut`).
        """
        if len(responses) != self._n:
            raise ValueError(f"{len(responses)} responses for {self._n} joints")
        kernels = [self._fitting(r) if r is not None else {0: 1.0} for r in responses]
        matrix, cut = self._matrix_of(kernels)
        self.cut = cut
        compliance = np.array([r.compliance if r is not None else 0.0 for r in responses])
        ticks = max(1, round(blend / self.period))
        old_matrix, old_compliance = self._matrix, self._compliance
        if self._blend is not None:
            # A blend in progress: the new one starts from the mix the last command was formed by (the
            # command is linear in the matrix and the compliance), so it continues without a step.
            was_matrix, was_compliance, _, left, of = self._blend
            w = left / of
            old_matrix = w * was_matrix + (1.0 - w) * old_matrix
            old_compliance = w * was_compliance + (1.0 - w) * old_compliance
        old_sags = bool(np.any(old_compliance > 0))
        self._blend = (old_matrix, old_compliance, old_sags, ticks, ticks)
        self._matrix, self._compliance = matrix, compliance
        self._rate = np.array([r.integral if r is not None else 0.0 for r in responses])
        self._integrating = (self._rate > 0).astype(float)
        self._integral = bool(self._rate.any())
        self._sum[list(restarted)] = 0.0
        self._sum[self._rate == 0] = 0.0
        self.responses = tuple(responses)
        self._holding = self._holding_of if np.any(compliance > 0) or old_sags else None
        return not cut

    def remodel(self) -> bool:
        """Follow the servos' new gains: the responses the ``remodel`` callable gives now, blended in
        (:meth:`set_responses`). Returns False when this lead's responses are fixed (no ``remodel``)."""
        if self._remodel is None:
            return False
        responses, restarted = self._remodel()
        if list(responses) != list(self.responses) or len(restarted):
            self.set_responses(responses, restarted=restarted)
        return True

    @property
    def target(self) -> np.ndarray:
        """The target of the tick :meth:`step` last formed a command for, shape (n,), SI (a view, valid until
        the next step)."""
        return self._target

    def reset(self, position: np.ndarray) -> None:
        """Restart at rest at ``position`` (shape (n,), SI): the targets of the next ``horizon`` ticks (and
        the past ones) are it."""
        p = np.asarray(position, dtype=float)
        self._ring[:] = p
        self._sum[:] = 0.0                              # torque on restarts the servos' integrals
        self._head = self._size - 1
        self._target = self._ring[self.past]
        self.clamp.reset(p)

    @property
    def window(self) -> int:
        """How many targets the kernels span (past, this tick's and ``horizon`` ahead)."""
        return self._size

    def _push(self, target: np.ndarray) -> int:
        h = self._head + 1
        if h == self._size:
            h = 0
        self._ring[h] = target
        self._ring[h + self._size] = target
        self._head = h
        return h

    def skip(self, target: np.ndarray) -> None:
        """Add the target of a deadline no tick ran for (an overslept one) without forming a command."""
        self._push(target)

    def step(self, target: np.ndarray, dt: float) -> np.ndarray:
        """Add the newest target (``horizon`` ticks ahead) and form this tick's command.

        Args:
            target: shape (n,), SI.
            dt: this tick's length (s), for the final filter.

        Returns:
            the command, shape (n,), SI: a view of an internal buffer, overwritten by the next call.
        """
        h = self._push(target)
        raw = self._raw
        self._matrix.dot(self._windows[h], out=raw)
        self._target = goal = self._targets[h]
        held = None
        if self._holding is not None:
            held = self._holding(goal)
            raw += held * self._compliance
        if self._blend is not None:
            self._blend_in(raw, h, held, self._blend)
        if not self._integral:
            return self.clamp.apply(raw, dt)
        return self._integrate(raw, h, goal, dt)

    def _integrate(self, raw: np.ndarray, h: int, goal: np.ndarray, dt: float) -> np.ndarray:
        """The command for servos with an integral term: ``raw`` less ``integral`` × the integral of what the
        lead adds (command − target, summed over each tick at the middle of its targets), which the servo's
        own integral would otherwise push back against; near rest on a constant window it is let go."""
        s, correction = self._sum, self._correction
        np.multiply(self._rate, s, out=correction)
        if np.all(np.abs(correction) < INTEGRAL_SNAP):
            first = h + 1
            window = self._ring[first:first + self._size]
            if np.all(window == window[-1]):
                s[:] = 0.0
                correction[:] = 0.0
        np.subtract(raw, correction, out=raw)
        cmd = self.clamp.apply(raw, dt)
        after = self._ring[h + 2 + self.past] if self.horizon else goal
        added = self._added                  # (cmd − (goal + after)/2)·dt, masked to the integrating joints
        np.add(goal, after, out=added)
        added *= 0.5
        np.subtract(cmd, added, out=added)
        added *= dt
        added *= self._integrating
        s += added
        return cmd

    def _blend_in(self, raw: np.ndarray, h: int, held: np.ndarray | None,
                  blend: tuple[np.ndarray, np.ndarray, bool, int, int]) -> None:
        """During a change of responses: ``raw`` (the new responses' command) becomes the mean of it and the
        old responses' command, the old one's weight falling linearly to 0. ``held``: the holding torque at
        this tick's target (None without a gravity term)."""
        old_matrix, old_compliance, old_sags, left, of = blend
        old = self._old_raw
        np.dot(old_matrix, self._windows[h], out=old)
        if held is not None and old_sags:
            np.add(old, np.multiply(held, old_compliance, out=self._old_sag), out=old)
        w = (left - 1) / of                                     # the old command's weight, down to 0
        raw *= 1.0 - w
        old *= w
        raw += old
        if left > 1:
            self._blend = (old_matrix, old_compliance, old_sags, left - 1, of)
        else:
            self._blend = None
            if not np.any(self._compliance > 0):
                self._holding = None                            # the old responses' gravity term is gone

    @property
    def settled(self) -> bool:
        """True when every target in the window is the newest one and the command is at rest on it."""
        first = self._head + 1
        window = self._ring[first:first + self._size]
        return bool(np.all(window == window[-1])) and self.clamp.settled and not self._sum.any()
