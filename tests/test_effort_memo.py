"""The twin's effort memo (the studio's re-check after an edit): the same efforts as computing every row, with
only the rows it has not seen computed; a full store starts again and stays right."""

from __future__ import annotations

import numpy as np

from servotween.sim.memo import EffortMemo
from servotween.sim.twin import Twin

JOINTS = [(j, j) for j in ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper")]


def states(rng, k):
    return rng.uniform(-1, 1, (k, 6)), rng.uniform(-2, 2, (k, 6)), rng.uniform(-10, 10, (k, 6))


def test_a_remembering_twin_gives_what_it_computes_and_computes_only_new_rows():
    plain, remembering = Twin("builtin:arm", JOINTS), Twin("builtin:arm", JOINTS)
    memo = remembering.remember()
    assert remembering.remember() is memo
    rng = np.random.default_rng(3)
    q, qd, qdd = states(rng, 50)
    assert np.array_equal(remembering.required_effort(q, qd, qdd), plain.required_effort(q, qd, qdd))
    assert memo.computed == 50
    # an edit changes a few rows: only those are computed, the rest are found, bit for bit
    q2, qd2, qdd2 = q.copy(), qd.copy(), qdd.copy()
    q2[10:14] += 0.1
    qdd2[40] = -qdd2[40]
    got = remembering.required_effort(q2, qd2, qdd2)
    assert memo.computed == 55
    assert np.array_equal(got, plain.required_effort(q2, qd2, qdd2))
    # all seen: nothing computed
    seen = remembering.required_effort(q[:5], qd[:5], qdd[:5])
    assert np.array_equal(seen, plain.required_effort(q[:5], qd[:5], qdd[:5]))
    assert memo.computed == 55


def oracle(q, qd, qdd):
    return q * 2 + qd * 3 + qdd


def test_a_full_memo_starts_again_and_stays_right():
    calls = []

    def required(q, qd, qdd):
        calls.append(len(q))
        return oracle(q, qd, qdd)

    memo = EffortMemo(required, 6, rows=8)
    rng = np.random.default_rng(4)
    first = states(rng, 6)
    assert np.array_equal(memo(*first), oracle(*first))
    second = tuple(np.vstack([a[:3], b]) for a, b in zip(first, states(rng, 4)))   # 3 seen + 4 new > 8 rows
    assert np.array_equal(memo(*second), oracle(*second))       # the 3 found, the 4 computed; the store restarts
    assert np.array_equal(memo(*(a[:3] for a in first)), oracle(*(a[:3] for a in first)))    # forgotten by the restart: computed again
    assert np.array_equal(memo(*(a[3:] for a in second)), oracle(*(a[3:] for a in second)))    # kept after it
    assert calls == [6, 4, 3]
    too_many = states(rng, 9)                                      # more than the store holds: computed, not kept
    assert np.array_equal(memo(*too_many), oracle(*too_many))
    assert np.array_equal(memo(*too_many), oracle(*too_many))
    assert calls == [6, 4, 3, 9, 9]
