"""Helpers shared by the benchmark scripts (run them as ``python bench/<name>.py``)."""

from __future__ import annotations

import platform
import statistics
import time

import numpy as np


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo), else what platform knows."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> str:
    """One line naming the machine and the versions that matter for the numbers."""
    return (f"machine: {platform.platform()} | CPU: {cpu_model()} | Python {platform.python_version()} | "
            f"numpy {np.__version__}")


def batch_times(fn, number: int, repeats: int) -> list[float]:
    """Seconds per call of ``fn`` in each of ``repeats`` batches of ``number`` calls."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - start) / number)
    return times


def median_time(fn, number: int, repeats: int) -> float:
    """Median seconds per call of ``fn`` over ``repeats`` batches of ``number`` calls."""
    return statistics.median(batch_times(fn, number, repeats))


def best_pair(ours, reference, number: int, repeats: int) -> tuple[float, float]:
    """Best (smallest) seconds per call of each of two functions over ``repeats`` rounds, each round one
    batch of ``number`` calls of either, alternating, so both see the same machine; a shared machine's
    noise only adds time, so the best batch is the measurement."""
    a, b = [], []
    for _ in range(repeats):
        a += batch_times(ours, number, 1)
        b += batch_times(reference, number, 1)
    return min(a), min(b)


def print_rows(rows: list[tuple[str, str, str]], value_width: int = 20) -> None:
    """Print (name, value, target) rows as an aligned table."""
    width = max(len(r[0]) for r in rows)
    for name, value, target in rows:
        print(f"  {name:<{width}}  {value:>{value_width}}  {target}")
