"""Efforts already computed, looked up by their exact state: for an editor that re-checks after each edit.

An edit of one key changes the motion near that key only (a local method; a whole-track spline changes more),
so most of the samples the torque check evaluates after an edit are, bit for bit, states it evaluated before.
:class:`EffortMemo` computes only the rows it has not seen and takes the others from its store.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

MEMO_ROWS = 100_000
"""Rows kept at most (about 30 MB at 6 joints, their keys included: a few hundred edits of a 10 s animation); a
full memo starts again empty."""


class EffortMemo:
    """``required(q, qd, qdd)`` with the rows seen before taken from a store.

    Args:
        required: the efforts of states, ``(q, qd, qdd) -> effort``, arrays of shape (k, n), SI; rows are
            independent of each other (as :func:`~servotween.sim.drives.inverse_dynamics`'s are).
        joints: n.
        rows: how many rows the store keeps at most.
    """

    def __init__(self, required: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray], joints: int,
                 rows: int = MEMO_ROWS):
        self._required = required
        self._index: dict[bytes, int] = {}
        self._store = np.empty((rows, joints))
        self.computed = 0
        """Rows computed so far (the others were found)."""

    def __call__(self, position: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray) -> np.ndarray:
        """Efforts, shape (k, n), equal to ``required``'s own for the same rows."""
        q, qd, qdd = (np.asarray(a, dtype=float) for a in (position, velocity, acceleration))
        state = np.ascontiguousarray(np.hstack([q, qd, qdd]))
        keys = state.view(np.dtype((np.void, state.shape[1] * state.itemsize))).ravel().tolist()
        index = self._index
        at = np.fromiter((index.get(k, -1) for k in keys), dtype=np.intp, count=len(keys))
        missing = np.flatnonzero(at < 0)
        if not missing.size:
            return self._store[at]
        computed = np.asarray(self._required(q[missing], qd[missing], qdd[missing]))
        self.computed += missing.size
        out = np.empty((len(keys), computed.shape[1]))
        hits = np.flatnonzero(at >= 0)
        out[hits] = self._store[at[hits]]               # before the store is written (a full one starts again)
        out[missing] = computed
        store = self._store
        if len(index) + missing.size > len(store):
            index.clear()
        if missing.size <= len(store):
            start = len(index)
            store[start:start + missing.size] = computed
            for j, i in enumerate(missing.tolist()):
                index.setdefault(keys[i], start + j)
        return out
