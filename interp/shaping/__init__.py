"""servotween.interp.shaping: curves changed after they are built — the animation principles' math.

Exact algebra on :class:`~servotween.interp.PPoly` (:mod:`.algebra`: delay, affine maps, sums, products,
windows, repeats), the response of a damped second-order system to a curve (:mod:`.response`: follow-through,
stored as a piecewise polynomial within a bound), and seeded smooth noise (:mod:`.noise`). numpy only; imports
nothing of servotween but :mod:`servotween.interp`.
"""
