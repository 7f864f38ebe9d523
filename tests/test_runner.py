"""The fixed-rate loop on a fake lock-step clock: absolute deadlines, skipped late ticks, stops, torque."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from servotween.controller.engine.backend import BackendError
from servotween.controller.engine.runner import StopFlag, run, stop_on_signals

from _fakes import FakeBackend, FakeClock, FakePlayer, PassThrough, fake_motion


def test_start_sequence_latches_the_measured_pose_before_torque():
    backend = FakeBackend(start=(0.1, -0.2, 0.03))
    player = FakePlayer(fake_motion(0.1))
    run(backend, player, PassThrough(), 100, handle_signals=False)
    assert backend.calls[:3] == [("read",), ("write",), ("torque", True)]
    np.testing.assert_array_equal(backend.goals[0], [0.1, -0.2, 0.03])
    np.testing.assert_array_equal(player.started_from, [0.1, -0.2, 0.03])
    assert backend.calls[3:5] == [("read",), ("write",)]  # then ticks: measure, then command


def test_each_tick_computes_its_command_before_it_reads():
    # The command does not depend on the tick's reading, so it is computed first: on a bus that happens while
    # the previous goals are on the wire, and nothing but the reading's decoding stands between a reply and
    # the goals going out. The goal written in a tick is the one its player step made before the read.
    backend = FakeBackend()
    player = FakePlayer(fake_motion(0.1))
    steps: list[tuple[int, np.ndarray]] = []
    step = player.step

    def recording_step(dt):
        out = step(dt)
        steps.append((len(backend.calls), out.copy()))
        return out

    player.step = recording_step
    run(backend, player, PassThrough(), 100, handle_signals=False)
    first_tick = 3                                          # after the start: read, write, torque on
    for i, (calls_before, cmd) in enumerate(steps):
        at = first_tick + 2 * i
        assert calls_before == at                           # stepped before the tick's read ...
        assert backend.calls[at:at + 2] == [("read",), ("write",)]    # ... which comes before its write
        np.testing.assert_array_equal(backend.goals[1 + i], cmd)


def test_deadlines_are_absolute_over_10000_ticks():
    # A clock that always wakes 0.3 ms late: relative sleeps would drift by 3 s over 10,000 ticks.
    clock = FakeClock(start=12.345, jitter=3e-4)
    backend = FakeBackend(clock=clock)
    player = FakePlayer(fake_motion(100.0))
    stats = run(backend, player, PassThrough(), 100, handle_signals=False)
    d = np.array(clock.deadlines)
    k = np.arange(1, d.size + 1)
    assert d.size == 10000
    np.testing.assert_allclose(d, 12.345 + k / 100, rtol=0, atol=1e-9)
    assert stats.ticks == 10000 and stats.late_ticks == 0 and stats.skipped == 0
    assert stats.lateness_percentile(99) == pytest.approx(0.3)
    # The player sees the real elapsed time between ticks, which sums to the run's duration.
    assert sum(player.dts) == pytest.approx(clock.t - 12.345) == pytest.approx(stats.duration)


def test_a_late_tick_is_counted_and_skipped_forward_never_bunched():
    clock = FakeClock(start=0.0)
    clock.oversleep[50] = 0.0351             # the 51st wait overshoots by 3.51 periods at 100 Hz
    backend = FakeBackend(clock=clock)
    player = FakePlayer(fake_motion(1.0))
    stats = run(backend, player, PassThrough(), 100, handle_signals=False)
    d = np.array(clock.deadlines)
    assert d[50] == pytest.approx(0.51)
    # The late tick runs once (at 0.5451 s); the next deadline is the first one still ahead: 0.55 s.
    assert d[51] == pytest.approx(0.55)
    assert np.all(np.diff(d) > 0.0099)        # never two deadlines closer than a period: no bunching
    assert np.all(np.isclose((d * 100) % 1, 0) | np.isclose((d * 100) % 1, 1))  # all on the grid
    assert stats.skipped == 3                 # 0.52, 0.53, 0.54 never ran
    assert stats.late_ticks == 4              # those three and the late tick itself
    assert stats.lateness_percentile(100) == pytest.approx(35.1)
    assert player.dts[50] == pytest.approx(0.0451) and player.dts[51] == pytest.approx(0.0049)


def test_a_slightly_late_tick_is_late_but_not_skipped():
    clock = FakeClock()
    clock.oversleep[10] = 0.004               # 0.4 period: late (> 1/5 period), not skipped
    stats = run(FakeBackend(clock=clock), FakePlayer(fake_motion(0.5)), PassThrough(), 100,
                handle_signals=False)
    assert stats.late_ticks == 1 and stats.skipped == 0
    assert np.all(np.isclose(np.diff(clock.deadlines), 0.01))


def test_tracking_error_is_reported_in_config_units():
    stats = run(FakeBackend(), FakePlayer(fake_motion(0.5)), PassThrough(), 100, handle_signals=False)
    err = stats.max_error
    assert stats.unit_names == ("deg", "deg", "m")
    assert 0 < err[0] < 30 and 0 < err[1] < 45   # degrees
    assert err[2] == pytest.approx(0.05)           # metres: the lift starts at 0 and is held at 0.05 m


def test_relax_turns_torque_off_at_the_end_and_hold_keeps_it():
    b = FakeBackend()
    run(b, FakePlayer(fake_motion(0.1)), PassThrough(), 100, torque="relax", handle_signals=False)
    assert b.calls[-1] == ("torque", False) and not b.torque
    b = FakeBackend()
    run(b, FakePlayer(fake_motion(0.1)), PassThrough(), 100, torque="hold", handle_signals=False)
    assert b.torque and ("torque", False) not in b.calls
    with pytest.raises(ValueError):
        run(FakeBackend(), FakePlayer(fake_motion(0.1)), PassThrough(), 100, torque="limp")


def test_a_stop_request_lets_the_player_finish_its_stop():
    flag = StopFlag()
    player = FakePlayer(fake_motion(10.0), stop_ticks=5)

    def on_tick(stats):
        flag.request()

    b = FakeBackend()
    stats = run(b, player, PassThrough(), 100, on_tick=on_tick, stop_requested=flag, ui_interval=0.0,
                torque="relax", handle_signals=False)
    assert stats.interrupted and not stats.aborted
    assert stats.ticks == 1 + 5                # the tick that saw no request, then five stopping ticks
    assert b.calls[-1] == ("torque", False)


def test_an_abort_stops_at_once_and_holds():
    flag = StopFlag()
    ticks = []

    def on_tick(stats):
        ticks.append(stats.ticks)
        if stats.ticks == 3:
            flag.abort()

    b = FakeBackend()
    stats = run(b, FakePlayer(fake_motion(10.0)), PassThrough(), 100, on_tick=on_tick, stop_requested=flag,
                ui_interval=0.0, torque="relax", handle_signals=False)
    assert stats.aborted and stats.ticks == 3
    assert b.torque                            # an abort holds even with the relax policy


def test_signals_first_requests_a_stop_second_aborts_and_handlers_are_restored():
    before = signal.getsignal(signal.SIGINT)
    flag = StopFlag()
    with stop_on_signals(flag):
        os.kill(os.getpid(), signal.SIGINT)
        assert flag.requested and not flag.aborted
        os.kill(os.getpid(), signal.SIGINT)
        assert flag.aborted
    assert signal.getsignal(signal.SIGINT) is before


def test_sigint_during_a_run_is_a_smooth_stop():
    player = FakePlayer(fake_motion(10.0), stop_ticks=4)

    def on_tick(stats):
        if stats.ticks == 20:
            os.kill(os.getpid(), signal.SIGINT)

    stats = run(FakeBackend(), player, PassThrough(), 100, on_tick=on_tick, ui_interval=0.0)
    assert stats.interrupted and not stats.aborted and stats.ticks == 24


def test_backend_error_propagates_and_closes_telemetry():
    closed = []

    class Sink:
        def write(self, *row):
            pass

        def close(self):
            closed.append(True)

    with pytest.raises(BackendError):
        run(FakeBackend(fail_after=30), FakePlayer(fake_motion(1.0)), PassThrough(), 100, telemetry=Sink(),
            handle_signals=False)
    assert closed == [True]


def test_a_signal_while_telemetry_is_flushed_does_not_cut_the_flush_short():
    # Ctrl-C pressed again and again: one that lands while the last rows are written is a stop request,
    # never a KeyboardInterrupt in the middle of the file.
    written = []

    class Sink:
        def write(self, *row):
            pass

        def close(self):
            os.kill(os.getpid(), signal.SIGINT)
            written.append("rows")

    stats = run(FakeBackend(), FakePlayer(fake_motion(0.1)), PassThrough(), 100, telemetry=Sink())
    assert written == ["rows"] and not stats.interrupted


def test_the_safety_filter_starts_from_the_pose_latched_at_torque_on():
    # The robot moved (a hand, gravity, encoder noise) between the caller's first reading and torque-on:
    # the filter starts where the goal was latched, so the first command is no step back to the old pose.
    from servotween.controller.engine.limits import JointLimits
    from servotween.controller.engine.player import Player
    from servotween.controller.engine.safety import SafetyFilter

    start = np.array([0.2, -0.1, 0.04])
    limits = JointLimits.build([-np.inf] * 3, [np.inf] * 3, [3.0, 3.0, 0.5], [15.0, 15.0, 2.5])
    safety = SafetyFilter(limits, np.zeros(3))                 # constructed from an older reading
    backend = FakeBackend(start=start)
    run(backend, Player(fake_motion(2.0), limits), safety, 100, handle_signals=False)
    np.testing.assert_allclose(backend.goals[1], start, atol=1e-4)   # the blend-in starts at rest there
    assert safety.events == []


def test_stats_tracking_error_over_many_ticks_read_while_running():
    """Largest and RMS |target − meas| per joint, in config units, as numpy computes them from every row,
    read part way (what the UI does) and at the end, over more ticks than are buffered between folds."""
    from servotween.controller.engine.stats import RunStats

    rng = np.random.default_rng(3)
    target, meas = rng.normal(size=(1000, 2)), rng.normal(size=(1000, 2))
    stats = RunStats(["a", "b"], 100.0, [2.0, 1.0], ["deg", "m"], 0.002, capacity=16)
    for i in range(1000):
        stats.record(i * 0.01, 0.0, target[i], meas[i])
        if i == 300:
            err = np.abs(target[:301] - meas[:301])
            assert np.array_equal(stats.max_error, err.max(axis=0) * [2.0, 1.0])
            np.testing.assert_allclose(stats.rms_error, np.sqrt((err ** 2).mean(axis=0)) * [2.0, 1.0], rtol=1e-12)
    err = np.abs(target - meas)
    assert np.array_equal(stats.max_error, err.max(axis=0) * [2.0, 1.0])
    np.testing.assert_allclose(stats.rms_error, np.sqrt((err ** 2).mean(axis=0)) * [2.0, 1.0], rtol=1e-12)
    assert stats.ticks == 1000 and stats.lateness_ms.shape == (1000,)
