"""The fixed-rate loop on a fake lock-step clock with the real Player and SafetyFilter: absolute deadlines,
skipped late ticks, stops, torque; the scheduler's tick inputs on their own."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from servotween.controller.cli.terminal import stop_on_signals
from servotween.controller.engine.backend import BackendError
from servotween.controller.engine.runner import Deadlines, LoopSettings, StopFlag, run
from servotween.controller.engine.stats import RunStats

from _fakes import FakeBackend, FakeClock, pipeline

RATE = LoopSettings(100)


def test_start_sequence_latches_the_measured_pose_before_torque():
    backend = FakeBackend(start=(0.1, -0.2, 0.03))
    p = pipeline(0.1, start=(0.1, -0.2, 0.03))
    run(backend, p, RATE)
    assert backend.calls[:3] == [("read",), ("write",), ("torque", True)]
    np.testing.assert_array_equal(backend.goals[0], [0.1, -0.2, 0.03])
    # The player's blend-in starts at the latched pose: the first command is a small step from it.
    np.testing.assert_allclose(backend.goals[1], [0.1, -0.2, 0.03], atol=1e-3)
    assert backend.calls[3:5] == [("read",), ("write",)]  # then ticks: measure, then command


def test_each_tick_computes_its_command_before_it_reads():
    # The command does not depend on the tick's reading, so it is computed first: on a bus that happens while
    # the previous goals are on the wire, and nothing but the reading's decoding stands between a reply and
    # the goals going out. The goal written in a tick is the one its player step made before the read.
    backend = FakeBackend()
    p = pipeline(0.1)
    steps: list[tuple[int, np.ndarray]] = []
    apply = p.safety.apply

    def recording_apply(desired, dt):
        out = apply(desired, dt)
        steps.append((len(backend.calls), out.copy()))
        return out

    p.safety.apply = recording_apply  # type: ignore[method-assign]
    run(backend, p, RATE)
    first_tick = 3                                          # after the start: read, write, torque on
    assert len(steps) > 10
    for i, (calls_before, cmd) in enumerate(steps):
        at = first_tick + 2 * i
        assert calls_before == at                           # computed before the tick's read ...
        assert backend.calls[at:at + 2] == [("read",), ("write",)]    # ... which comes before its write
        np.testing.assert_array_equal(backend.goals[1 + i], cmd)


def test_deadlines_are_absolute_over_10000_ticks():
    # A clock that always wakes 0.3 ms late: relative sleeps would drift by 3 s over 10,000 ticks.
    clock = FakeClock(start=12.345, jitter=3e-4)
    backend = FakeBackend(clock=clock)
    p = pipeline(99.0)
    seen = []
    stats = run(backend, p, LoopSettings(100, ui_interval=0.0),
                on_tick=lambda st: seen.append((st.duration, p.player.state.elapsed)))
    d = np.array(clock.deadlines)
    k = np.arange(1, d.size + 1)
    assert d.size == stats.ticks > 9900
    np.testing.assert_allclose(d, 12.345 + k / 100, rtol=0, atol=1e-9)
    assert stats.late_ticks == 0 and stats.skipped == 0
    assert stats.lateness_percentile(99) == pytest.approx(0.3)
    # The player steps through the real elapsed time between ticks, which sums to the run's duration.
    duration, elapsed = np.array(seen).T
    np.testing.assert_allclose(elapsed[:9000], duration[:9000], rtol=0, atol=1e-9)


def test_deadlines_skip_overslept_ones_and_give_each_tick_its_measured_length():
    clock = FakeClock(start=0.0)
    clock.oversleep[50] = 0.0351             # the 51st wait overshoots by 3.51 periods at 100 Hz
    d = Deadlines(clock, 0.01, on_grid=False)
    inputs = []
    skipped = []
    for _ in range(60):
        inputs.append(d.wait())
        skipped.append(d.skipped)
    assert inputs[50].time == pytest.approx(0.5451) and inputs[50].lateness == pytest.approx(0.0351)
    assert inputs[50].dt == pytest.approx(0.0451) and skipped[50] == 3
    assert inputs[51].time == pytest.approx(0.55) and inputs[51].dt == pytest.approx(0.0049)
    assert sum(skipped) == 3
    # On the control grid (a run with a lead) the pipeline advances by the deadlines passed instead.
    clock = FakeClock(start=0.0)
    clock.oversleep[50] = 0.0351
    d = Deadlines(clock, 0.01, on_grid=True)
    dts = [d.wait().dt for _ in range(60)]
    assert dts[50] == pytest.approx(0.01) and dts[51] == pytest.approx(0.04)
    assert np.allclose(dts[:50], 0.01)


def test_a_late_tick_is_counted_and_skipped_forward_never_bunched():
    clock = FakeClock(start=0.0)
    clock.oversleep[50] = 0.0351             # the 51st wait overshoots by 3.51 periods at 100 Hz
    backend = FakeBackend(clock=clock)
    p = pipeline(1.0)
    seen = []
    stats = run(backend, p, LoopSettings(100, ui_interval=0.0),
                on_tick=lambda st: seen.append((st.duration, p.player.state.elapsed)))
    d = np.array(clock.deadlines)
    assert d[50] == pytest.approx(0.51)
    # The late tick runs once (at 0.5451 s); the next deadline is the first one still ahead: 0.55 s.
    assert d[51] == pytest.approx(0.55)
    assert np.all(np.diff(d) > 0.0099)        # never two deadlines closer than a period: no bunching
    assert np.all(np.isclose((d * 100) % 1, 0) | np.isclose((d * 100) % 1, 1))  # all on the grid
    assert stats.skipped == 3                 # 0.52, 0.53, 0.54 never ran
    assert stats.late_ticks == 4              # those three and the late tick itself
    assert stats.lateness_percentile(100) == pytest.approx(35.1)
    # The late tick's step covers the time overslept, so the animation keeps to the clock.
    assert seen[50] == pytest.approx((0.5451, 0.5451)) and seen[51] == pytest.approx((0.55, 0.55))


def test_a_slightly_late_tick_is_late_but_not_skipped():
    clock = FakeClock()
    clock.oversleep[10] = 0.004               # 0.4 period: late (> 1/5 period), not skipped
    stats = run(FakeBackend(clock=clock), pipeline(0.5), RATE)
    assert stats.late_ticks == 1 and stats.skipped == 0
    assert np.all(np.isclose(np.diff(clock.deadlines), 0.01))


def test_tracking_error_is_reported_in_config_units():
    stats = run(FakeBackend(), pipeline(0.5), RATE)
    err = stats.max_error
    assert stats.unit_names == ("deg", "deg", "m")
    assert 0 < err[0] < 30 and 0 < err[1] < 45   # degrees
    assert 0 < err[2] < 0.05                       # metres: the lift blends from 0 to its held 0.05 m


def test_relax_turns_torque_off_at_the_end_and_hold_keeps_it():
    b = FakeBackend()
    run(b, pipeline(0.1), LoopSettings(100, torque="relax"))
    assert b.calls[-1] == ("torque", False) and not b.torque
    b = FakeBackend()
    run(b, pipeline(0.1), LoopSettings(100, torque="hold"))
    assert b.torque and ("torque", False) not in b.calls
    with pytest.raises(ValueError):
        LoopSettings(100, torque="limp")  # type: ignore[arg-type]


def test_a_stop_request_ramps_the_player_to_rest_then_ends():
    flag = StopFlag()
    p = pipeline(10.0)
    requested_at = []

    def on_tick(stats):
        if stats.ticks == 150 and not flag.requested:         # well into the motion, moving
            flag.request()
            requested_at.append(stats.ticks)

    b = FakeBackend()
    stats = run(b, p, LoopSettings(100, torque="relax", ui_interval=0.0), stop=flag, on_tick=on_tick)
    assert stats.interrupted and not stats.aborted
    assert p.player.done and p.player.speed == 0.0
    # It ran on while the speed ramped down (at most 0.5 s from full speed), far short of the 10 s motion.
    assert 150 + 5 < stats.ticks <= 150 + 60
    goals = np.array(b.goals[1:])
    v = np.diff(goals, axis=0) * 100
    assert np.all(v[-1] == 0) and np.all(np.abs(v[-5:]) < 0.01)     # the commands come to rest
    assert np.max(np.abs(np.diff(v, axis=0) * 100)) <= 15.0 + 1e-6   # no acceleration beyond the limits
    assert b.calls[-1] == ("torque", False)


def test_an_abort_stops_at_once_and_holds():
    flag = StopFlag()

    def on_tick(stats):
        if stats.ticks == 3:
            flag.abort()

    b = FakeBackend()
    stats = run(b, pipeline(10.0), LoopSettings(100, torque="relax", ui_interval=0.0), stop=flag, on_tick=on_tick)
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


def test_the_loop_installs_no_signal_handler():
    before = signal.getsignal(signal.SIGINT)
    seen = []

    def on_tick(stats):
        seen.append(signal.getsignal(signal.SIGINT))

    run(FakeBackend(), pipeline(0.2), LoopSettings(100, ui_interval=0.0), on_tick=on_tick)
    assert seen and all(h is before for h in seen)


def test_sigint_during_a_run_under_the_command_line_handlers_is_a_smooth_stop():
    p = pipeline(10.0)
    flag = StopFlag()

    def on_tick(stats):
        if stats.ticks == 20:
            os.kill(os.getpid(), signal.SIGINT)

    with stop_on_signals(flag):
        stats = run(FakeBackend(), p, LoopSettings(100, ui_interval=0.0), stop=flag, on_tick=on_tick)
    assert stats.interrupted and not stats.aborted and p.player.done
    assert 20 < stats.ticks < 10 * 100


def test_backend_error_propagates_and_closes_telemetry():
    closed = []

    class Sink:
        def write(self, *row):
            pass

        def close(self):
            closed.append(True)

    with pytest.raises(BackendError):
        run(FakeBackend(fail_after=30), pipeline(1.0), RATE, telemetry=Sink())
    assert closed == [True]


def test_a_signal_while_telemetry_is_flushed_does_not_cut_the_flush_short():
    # Ctrl-C pressed again and again: one that lands while the last rows are written is a stop request,
    # never a KeyboardInterrupt in the middle of the file (the command line's handlers span the whole run).
    written = []

    class Sink:
        def write(self, *row):
            pass

        def close(self):
            os.kill(os.getpid(), signal.SIGINT)
            written.append("rows")

    flag = StopFlag()
    with stop_on_signals(flag):
        stats = run(FakeBackend(), pipeline(0.1), RATE, stop=flag, telemetry=Sink())
    assert written == ["rows"] and not stats.interrupted and flag.requested


def test_the_safety_filter_starts_from_the_pose_latched_at_torque_on():
    # The robot moved (a hand, gravity, encoder noise) between the caller's first reading and torque-on:
    # the filter starts where the goal was latched, so the first command is no step back to the old pose.
    start = np.array([0.2, -0.1, 0.04])
    p = pipeline(2.0, start=(0.0, 0.0, 0.0))                   # constructed from an older reading
    backend = FakeBackend(start=start)
    run(backend, p, RATE)
    np.testing.assert_allclose(backend.goals[1], start, atol=1e-4)   # the blend-in starts at rest there
    assert p.safety.events == []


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


def test_lateness_percentiles_are_numpys():
    rng = np.random.default_rng(5)
    for n in (1, 2, 7, 100, 1001):
        stats = RunStats(["a"], 100.0, np.ones(1), ["deg"], 0.002, capacity=16)
        for late in rng.exponential(1e-4, size=n) - 2e-5:
            stats.record(0.0, float(late), np.zeros(1), np.zeros(1))
        for q in (0, 1, 25, 50, 62.5, 99, 99.9, 100):
            assert stats.lateness_percentile(q) == np.percentile(stats.lateness_ms, q)
