"""Loop progress: each completed loop is reported at the run time it ended, also when many loops pass
between two display updates (lock-step playback runs far faster than the display refreshes)."""

from __future__ import annotations

import io

import numpy as np
import pytest

from servotween.controller.cli.main import main
from servotween.controller.cli.terminal import PlainDisplay
from servotween.controller.document.motion import Motion
from servotween.controller.engine.limits import JointLimits
from servotween.controller.engine.player import Player
from servotween.controller.engine.runner import StopFlag
from servotween.controller.session.playback import Playback
from servotween.interp import quintic_hermite

LIMITS = JointLimits.build([-2.0], [2.0], [2.0], [10.0])
DT = 0.01


def motion(duration=1.0):
    """0 → 0.3 → 0 rad, at rest at every key: loops wrap directly (no join)."""
    y = np.array([[0.0], [0.3], [0.0]])
    curve = quintic_hermite([0.0, duration / 2, duration], y, np.zeros_like(y), np.zeros_like(y))
    return Motion(["a"], "rad", curve, [0], key_times=[0.0, duration / 2, duration]).bind(["a"], np.ones(1),
                                                                                          np.zeros(1))


@pytest.mark.parametrize("loops", [4, 0])
def test_loops_passed_between_updates_report_their_own_end_times(loops):
    p = Player(motion(), LIMITS, loops=loops)
    p.start(np.zeros(1))
    playback = Playback(p, StopFlag(), loops)
    out = io.StringIO()
    display = PlainDisplay("m", loops, out)
    for _ in range(350):              # 3.5 s of ticks, then one display update (as --fast does)
        p.step(DT)
    playback.between_ticks(350, 0)
    display.update(playback.status)
    lines = out.getvalue().splitlines()
    assert lines == ["loop 1 done at 1.00 s", "loop 2 done at 2.00 s", "loop 3 done at 3.00 s"]
    assert p.loop_end_times == pytest.approx([1.0, 2.0, 3.0], abs=1e-9)


def test_a_tick_spanning_loops_interpolates_their_ends():
    p = Player(motion(), LIMITS, loops=5)
    p.start(np.zeros(1))
    p.step(0.5)
    p.step(2.0)                        # crosses the ends of loops 1 and 2 (at 1.0 s and 2.0 s)
    assert p.loop == 3
    assert p.loop_end_times == pytest.approx([1.0, 2.0], abs=1e-9)


def test_play_fast_prints_each_loops_own_time(tmp_path, capsys):
    anim = tmp_path / "nod.yaml"
    anim.write_text("keyframes:\n  - {t: 0, pose: {base: 0}, ease: in_out}\n"
                    "  - {t: 0.3, pose: {base: 10}, ease: in_out}\n  - {t: 0.6, pose: {base: 0}, ease: in_out}\n")
    assert main(["play", str(anim), "--fast", "--loop", "3"]) == 0
    out = capsys.readouterr().out
    done = [float(line.split()[-2]) for line in out.splitlines() if line.startswith("loop ")]
    assert len(done) == 2
    assert done[1] - done[0] == pytest.approx(0.6, abs=0.011)     # one loop apart, not the same time
    total = float(next(line for line in out.splitlines() if line.startswith("duration:")).split()[1])
    assert done[1] < total - 0.5
