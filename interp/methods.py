"""The registry of scalar interpolation methods: method name → constructor, options and scope.

The controller resolves a track's method names here and calls :func:`build`; every method returns a
PPoly whose breakpoints include the key times (a one-key track is a constant, see ``basic.constant``).

A track may be asked to be at rest at its first and/or last key (:func:`build`'s ``rest``), each method in
its own terms (:attr:`Method.rest`): the Hermite methods whose end slopes are zero by definition
(``catmull_rom``, ``cardinal``, ``kochanek_bartels``) and ``step`` already are; ``pchip`` and ``hermite`` take
slope 0 there; ``cubic_spline`` clamps that end (slope 0); ``linear`` and ``polynomial``, which have no end
slope to choose, ease their end segment as an ``in`` (last key) or ``out`` (first key) ease with the
default curve does (:func:`~servotween.interp.easing.apply_ease`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np

from .basic import linear, step
from .cubic_spline import cubic_spline
from .easing import apply_ease
from .errors import InterpolationError
from .polynomial import polynomial
from .ppoly import PPoly
from .tangents import cardinal, catmull_rom, hermite_track, kochanek_bartels, pchip


@dataclass(frozen=True)
class Method:
    """One interpolation method.

    Attributes:
        name: the method's name in animation files (``step``, ``linear``, ...).
        constructor: ``f(x, y, **options) -> PPoly`` (``hermite`` also takes ``slopes``).
        options: allowed option names and their defaults.
        whole_track: True when the method must cover a joint's whole track (``cubic_spline``,
            ``polynomial``); False when it may be chosen per segment.
        takes_slopes: True when explicit per-key slopes (``tangent``) are used.
        rest: how the track is made to be at rest at an end key (module docstring): ``own`` (its velocity
            there is always 0), ``constructor`` (the constructor takes ``rest=(start, end)``) or ``ease``
            (:func:`build` eases the end segment).
    """

    name: str
    constructor: Callable[..., PPoly]
    options: Mapping[str, object] = field(default_factory=dict)
    whole_track: bool = False
    takes_slopes: bool = False
    rest: Literal["own", "constructor", "ease"] = "own"


def _registry(*methods: Method) -> Mapping[str, Method]:
    return MappingProxyType({m.name: m for m in methods})


METHODS: Mapping[str, Method] = _registry(
    Method("step", step),
    Method("linear", linear, rest="ease"),
    Method("polynomial", polynomial, {"solver": "barycentric"}, whole_track=True, rest="ease"),
    Method("cubic_spline", cubic_spline, {"boundary": "natural"}, whole_track=True, rest="constructor"),
    Method("hermite", hermite_track, takes_slopes=True, rest="constructor"),
    Method("catmull_rom", catmull_rom),
    Method("cardinal", cardinal, {"tension": 0.0}),
    Method("kochanek_bartels", kochanek_bartels, {"tension": 0.0, "continuity": 0.0, "bias": 0.0}),
    Method("pchip", pchip, rest="constructor"),
)


def get_method(name: str) -> Method:
    """The registered method ``name``; InterpolationError naming the valid ones otherwise."""
    try:
        return METHODS[name]
    except (KeyError, TypeError):
        raise InterpolationError(
            f"unknown interpolation method {name!r}; valid: {', '.join(METHODS)}") from None


def build(method: str, x, y, *, slopes=None, slopes_in=None, rest=(False, False), **options) -> PPoly:
    """Build a track with a registered method.

    Args:
        method: a name of :data:`METHODS`.
        x: key times (s), shape (n,), strictly increasing.
        y: key values, shape (n,) or (n, D).
        slopes: ``hermite`` only: value per second, shape like ``y``, NaN where a key takes its
            Catmull-Rom slope.
        slopes_in: ``hermite`` only: broken tangents, the slope arriving at each key (NaN: the key's
            ``slopes`` one); see :func:`~servotween.interp.tangents.hermite_track`.
        rest: (start, end): the track leaves its first key / arrives at its last key at rest (zero
            velocity), by the method's own rule (module docstring).
        **options: the method's options (see ``METHODS[method].options``); missing ones take defaults.

    Returns:
        the track as a PPoly.
    """
    m = get_method(method)
    unknown = sorted(set(options) - set(m.options))
    if unknown:
        valid = ", ".join(m.options) if m.options else "none"
        raise InterpolationError(
            f"unknown option {unknown[0]!r} for interpolation method {m.name!r}; valid options: {valid}")
    for name, given in (("slopes", slopes), ("slopes_in", slopes_in)):
        if given is not None:
            if not m.takes_slopes:
                raise InterpolationError(f"explicit slopes (tangent) only apply to 'hermite', not {m.name!r}")
            options = {**options, name: given}
    start, end = bool(rest[0]), bool(rest[1])
    if m.rest == "constructor" and (start or end):
        options = {**options, "rest": (start, end)}
    curve = m.constructor(x, y, **options)
    if m.rest == "ease" and (start or end):
        n = np.size(x)
        arrive, leave = np.zeros(n, bool), np.zeros(n, bool)
        arrive[-1], leave[0] = end, start
        curve = apply_ease(curve, arrive, leave, times=x)
    return curve
