"""Loading and baking a long recorded animation, against a plain script doing the same with json/PyYAML + scipy.

Run:  python bench/bench_load.py [--keys N] [--repeats R] [--yaml-repeats R]

Writes, in a temporary folder (removed afterwards), one motion-capture-like animation of N keyframes
(default 100,000: 833 s recorded at 120 Hz) for the bundled arm's 6 joints, as JSON and as YAML: every
key poses every joint, values with 3 decimals following smooth random motion plus sensor noise, the
file's method ``cubic_spline`` (natural). Then, for each format, alternating in one process:

  reference  json.load / yaml.load(Loader=yaml.CSafeLoader), gather the keys into arrays, scipy's
             CubicSpline (natural), sample it every 10 ms from the first to the last key;
  bake       ``servotween bake FILE --rate 100 -o OUT.csv`` through the command's own function: read
             the file, validate it, compile the curves, sample and write the CSV.

The reference runs with Python's default garbage-collector settings, bake as the command runs: it reads
the animation with the cyclic collector paused (the command line's setting, ``collector_paused``; the
library changes none). Each timing ends with a full collection, so work that either side defers is
counted. Prints the best time of each over the rounds
(noise on a shared machine only adds time), their ratio bake / reference (target <= 3) and the median
of the rounds' own ratios, how far bake's CSV is from scipy's samples (the same curve, written with 10
significant digits), and where bake's time goes.
"""

from __future__ import annotations

import argparse
import gc
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy
import yaml
from scipy.interpolate import CubicSpline

from servotween.controller.cli import bake
from servotween.controller.cli.terminal import collector_paused
from servotween.controller.document.animation import parse_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.source import load_document
from _common import machine

JOINTS = ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper")
RATE_HZ = 100.0


def motion(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Times (n,) at 120 Hz (µs resolution) and degrees (n, 6): three random slow sines per joint plus 0.05° noise."""
    rng = np.random.default_rng(seed)
    t = np.round(np.arange(n) / 120.0, 6)
    y = np.empty((n, len(JOINTS)))
    for j in range(len(JOINTS)):
        f, a, p = rng.uniform(0.02, 0.4, 3), rng.uniform(5, 40, 3), rng.uniform(0, 2 * np.pi, 3)
        y[:, j] = (a[:, None] * np.sin(2 * np.pi * f[:, None] * t + p[:, None])).sum(axis=0)
    return t, np.round(y + rng.normal(0, 0.05, y.shape), 3)


def as_json(t: np.ndarray, y: np.ndarray) -> str:
    """The animation as JSON, one keyframe per line (as recorders write it)."""
    head = ['{', '  "name": "mocap",', '  "units": "deg",', '  "interpolation": "cubic_spline",',
            f'  "joints": {json.dumps(list(JOINTS))},', '  "keyframes": [']
    rows = ["    " + json.dumps({"t": ti, "pose": dict(zip(JOINTS, yi))}) for ti, yi in zip(t.tolist(), y.tolist())]
    return "\n".join(head) + "\n" + ",\n".join(rows) + "\n  ]\n}\n"


def as_yaml(t: np.ndarray, y: np.ndarray) -> str:
    """The animation as YAML: a block list of keys, each pose a flow mapping."""
    lines = ["name: mocap", "units: deg", "interpolation: cubic_spline", f"joints: [{', '.join(JOINTS)}]",
             "keyframes:"]
    for ti, yi in zip(t.tolist(), y.tolist()):
        lines.append(f"  - t: {ti!r}")
        lines.append(f"    pose: {{{', '.join(f'{j}: {v!r}' for j, v in zip(JOINTS, yi))}}}")
    return "\n".join(lines) + "\n"


def reference(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The plain script: load, gather, spline, sample. Returns (times, positions)."""
    with open(path, encoding="utf-8") as f:
        doc = json.load(f) if path.suffix == ".json" else yaml.load(f, Loader=REFERENCE_LOADER)
    joints, keys = doc["joints"], doc["keyframes"]
    t = np.array([k["t"] for k in keys], dtype=float)
    y = np.array([[k["pose"][j] for j in joints] for k in keys], dtype=float)
    spline = CubicSpline(t, y, bc_type="natural")
    ts = bake.sample_times((float(t[0]), float(t[-1])), RATE_HZ)
    return ts, spline(ts)


REFERENCE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def ours(path: Path, out: Path) -> None:
    """`servotween bake PATH --rate 100 -o OUT --force`, in process."""
    bake.run(argparse.Namespace(animation=str(path), rate=RATE_HZ, output=str(out), force=True))


def timed(fn, *args) -> float:
    """Seconds of ``fn(*args)`` from a clean heap, including one full garbage collection after it (so that
    collection work either side pauses or defers is counted)."""
    gc.collect()
    start = time.perf_counter()
    fn(*args)
    gc.collect()
    return time.perf_counter() - start


def stages(path: Path, out: Path, rounds: int = 3) -> list[tuple[str, float]]:
    """Seconds of each step of bake (best of ``rounds``; the steps as bake.run does them, one by one)."""
    names = ("read", "validate", "compile", "sample + write CSV")
    best = [float("inf")] * len(names)
    for _ in range(rounds):
        gc.collect()
        marks = [time.perf_counter()]
        with collector_paused():
            root = load_document(path)
            marks.append(time.perf_counter())
            anim = parse_animation(root, path)
            del root
        marks.append(time.perf_counter())
        m = compile_animation(anim)
        marks.append(time.perf_counter())
        with open(out, "w", newline="", encoding="utf-8") as f:
            bake.write_csv(f, m, RATE_HZ)
        marks.append(time.perf_counter())
        best = [min(s, b - a) for s, a, b in zip(best, marks, marks[1:])]
        del anim, m
    return list(zip(names, best))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keys", type=int, default=100_000, help="keyframes in the file (6 joints each)")
    ap.add_argument("--repeats", type=int, default=5, help="rounds for JSON (best taken)")
    ap.add_argument("--yaml-repeats", type=int, default=3, help="rounds for YAML (best taken)")
    args = ap.parse_args()

    print(f"{machine()} | scipy {scipy.__version__} | PyYAML {yaml.__version__}, LibYAML: "
          f"{yaml.__with_libyaml__} (reference loader {REFERENCE_LOADER.__name__})")
    t, y = motion(args.keys)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for suffix, text, repeats in ((".json", as_json(t, y), args.repeats),
                                      (".yaml", as_yaml(t, y), args.yaml_repeats)):
            path, out = folder / f"mocap{suffix}", folder / "out.csv"
            path.write_text(text, encoding="utf-8")
            ref_times, ours_times = [], []
            for _ in range(repeats):
                ref_times.append(timed(reference, path))
                ours_times.append(timed(ours, path, out))
            baked = np.loadtxt(out, delimiter=",", skiprows=1)
            ts, expected = reference(path)
            assert baked.shape == (ts.size, 1 + len(JOINTS)) and np.allclose(baked[:, 0], ts, rtol=1e-9, atol=0)
            error = float(np.max(np.abs(baked[:, 1:] - expected)))
            ratios = sorted(a / b for a, b in zip(ours_times, ref_times))
            rows.append((suffix[1:].upper(), len(text) / 1e6, min(ref_times), min(ours_times),
                         ratios[len(ratios) // 2], error, repeats, stages(path, out)))

    print(f"\n{args.keys:,} keyframes x {len(JOINTS)} joints, sampled at {RATE_HZ:g} Hz "
          f"({ts.size:,} rows); best of R alternating rounds\n")
    print(f"{'file':<6}{'MB':>7}{'R':>4}{'reference (s)':>16}{'bake (s)':>11}{'ratio':>8}  target   "
          f"{'median ratio':>14}{'max |bake - scipy|':>20}")
    for name, mb, ref, mine, median, error, repeats, _ in rows:
        ratio = mine / ref
        print(f"{name:<6}{mb:>7.1f}{repeats:>4}{ref:>16.3f}{mine:>11.3f}{ratio:>8.2f}  <= 3 "
              f"{'ok' if ratio <= 3 else 'MISSED':<6}{median:>11.2f}{error:>20.1e}")
    print("\n(ratio: of the best times; median ratio: of the rounds' own ratios)")
    print("\nwhere bake's time goes (best of 3 runs, step by step, s):")
    for name, *_, parts in rows:
        print(f"  {name:<5}" + "   ".join(f"{n} {s:.3f}" for n, s in parts))


if __name__ == "__main__":
    main()
