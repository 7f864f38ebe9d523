"""Statistics of one playback run: tick timing and tracking error, and the summary printed at the end.

Definitions (as docs/playing.md uses them):

- *lateness* of a tick: how long after its deadline the tick started (s; reported in ms);
- a *late* tick started more than ``late_tolerance`` after its deadline (the runner's default is a fifth
  of a period); a *skipped* tick is a deadline the loop overslept by more than a whole period — it is
  counted as late and never run afterwards;
- *tracking error* of a joint: ``|target − meas|`` within one telemetry row (where the animation, after
  speed, blend-in and the safety filter, says the joint should be at a tick, against the position read at
  the start of the same tick), in the robot config's units; the summary gives its largest value and its
  root mean square over the run.
"""

from __future__ import annotations

import sys
from typing import IO, TYPE_CHECKING, Sequence

import numpy as np

if TYPE_CHECKING:
    from .faults import FaultReport


_FOLD = 256  # ticks of tracking errors kept before they are folded into the running figures


class RunStats:
    """Counters filled by the runner, one :meth:`record` per executed tick.

    Args:
        joints: joint names, length n.
        rate_hz: the control rate.
        to_units: shape (n,), factors from SI to the config's units (180/π for hinge joints in a degree
            config, 1 otherwise).
        unit_names: per joint, the name of its unit (``deg``, ``rad``, ``m``) for the summary.
        late_tolerance: a tick later than this (s) counts as late.
        capacity: initial size of the lateness buffer (grown by doubling; no per-tick allocation).
    """

    def __init__(self, joints: Sequence[str], rate_hz: float, to_units: np.ndarray,
                 unit_names: Sequence[str], late_tolerance: float, capacity: int = 4096):
        self.joints = tuple(joints)
        self.unit_names = tuple(unit_names)
        self.rate_hz = float(rate_hz)
        self.to_units = np.asarray(to_units, dtype=float)
        self.late_tolerance = float(late_tolerance)
        self.ticks = 0
        self.late_ticks = 0
        self.skipped = 0
        self.duration = 0.0
        self.interrupted = False
        self.aborted = False
        self.faults: list[FaultReport] = []
        self.failure: FaultReport | None = None
        self.stale_readings = 0
        self._lateness = np.empty(max(16, int(capacity)))
        self._max_error = np.zeros(len(self.joints))
        self._sum_sq = np.zeros(len(self.joints))
        # The latest ticks' target − meas, folded into the two above every _FOLD ticks and when read (one
        # numpy call a tick instead of five).
        self._errors = np.empty((_FOLD, len(self.joints)))
        self._rows = list(self._errors)
        self._pending = 0

    def record(self, time: float, lateness: float, target: np.ndarray, meas: np.ndarray) -> None:
        """One executed tick: its time since start (s), lateness (s), target and measurement (n,) SI."""
        i = self.ticks
        if i == self._lateness.size:
            self._lateness = np.concatenate([self._lateness, np.empty(i)])
        self._lateness[i] = lateness
        self.ticks = i + 1
        if lateness > self.late_tolerance:
            self.late_ticks += 1
        self.duration = time
        k = self._pending
        np.subtract(target, meas, self._rows[k])
        self._pending = k + 1
        if k + 1 == _FOLD:
            self._fold()

    def _fold(self) -> None:
        """Fold the pending errors into the running largest |error| and sum of squares."""
        e = np.abs(self._errors[: self._pending])
        self._pending = 0
        if e.size:
            np.maximum(self._max_error, e.max(axis=0), out=self._max_error)
            self._sum_sq += np.einsum("ij,ij->j", e, e)

    def skip(self, n: int) -> None:
        """``n`` deadlines were overslept and will never run: they count as late."""
        self.skipped += n
        self.late_ticks += n

    @property
    def lateness_ms(self) -> np.ndarray:
        """Lateness of every executed tick, shape (ticks,), milliseconds."""
        return self._lateness[: self.ticks] * 1e3

    def lateness_percentile(self, q: float) -> float:
        """The q-th percentile (0–100) of the executed ticks' lateness, ms (0 before any tick): numpy's default
        (linear) percentile, from the sorted values (``np.percentile`` imports ``numpy.ma`` on first use, a
        hundredth of a second of a command's run)."""
        if not self.ticks:
            return 0.0
        values = np.sort(self.lateness_ms)
        at = (values.size - 1) * (q / 100.0)       # between the values at i and i + 1, a fraction f of the way
        i = min(int(at), values.size - 1)
        f = at - i
        lo, hi = float(values[i]), float(values[min(i + 1, values.size - 1)])
        return hi - (hi - lo) * (1.0 - f) if f >= 0.5 else lo + (hi - lo) * f

    @property
    def late_fraction(self) -> float:
        """Late ticks over all deadlines (executed + skipped)."""
        total = self.ticks + self.skipped
        return self.late_ticks / total if total else 0.0

    @property
    def max_error(self) -> np.ndarray:
        """Largest ``|target − meas|`` per joint, shape (n,), config units."""
        self._fold()
        return self._max_error * self.to_units

    @property
    def rms_error(self) -> np.ndarray:
        """Root mean square of ``|target − meas|`` over the executed ticks per joint, shape (n,), config units."""
        self._fold()
        return np.sqrt(self._sum_sq / max(self.ticks, 1)) * self.to_units

    def summary_rows(self) -> list[tuple[str, str]]:
        """(label, value) pairs of the end-of-run summary."""
        outcome = ("aborted" if self.aborted else "stopped" if self.interrupted else "done")
        if self.failure is not None:
            outcome = f"fault: {self.failure.fault.replace('_', ' ')} on joint {self.failure.joint}"
        rows = [
            ("outcome", outcome),
            ("duration", f"{self.duration:.3f} s"),
            ("ticks", f"{self.ticks} at {self.rate_hz:g} Hz"),
            ("late ticks", f"{self.late_ticks} ({100 * self.late_fraction:.2f} %, {self.skipped} skipped)"),
            ("lateness p50 / p99 / max",
             f"{self.lateness_percentile(50):.3f} / {self.lateness_percentile(99):.3f} / "
             f"{self.lateness_percentile(100):.3f} ms"),
        ]
        if self.faults or self.stale_readings:
            rows.append(("faults", f"{len(self.faults)} ({self.stale_readings} stale readings)"))
        rows += [(f"|target − meas| {name}", f"max {err:.3f}, RMS {rms:.3f} {unit}")
                 for name, err, rms, unit in zip(self.joints, self.max_error, self.rms_error, self.unit_names)]
        return rows


def print_summary(stats: RunStats, file: IO[str] | None = None) -> None:
    """Print the summary: a rich table when ``file`` is a terminal, ``label: value`` lines otherwise."""
    file = sys.stdout if file is None else file
    rows = stats.summary_rows()
    if file.isatty():
        from rich.console import Console
        from rich.table import Table

        table = Table(title="playback", show_header=False, box=None, padding=(0, 2))
        table.add_column(style="bold")
        table.add_column(justify="right")
        for label, value in rows:
            table.add_row(label, value)
        Console(file=file).print(table)
    else:
        for label, value in rows:
            print(f"{label}: {value}", file=file)
