"""The studio in a browser: from releasing a dragged key to the redrawn curves and violations, and the robot
view's frame rate.

A 6-joint, 30-key animation (every key posing every joint of the bundled arm, some of them beyond its limits,
so there are violations to draw) is opened in the studio on the bundled arm; Debian's Chromium, driven by
Playwright, drags a key ``--drags`` times (alternately up and down, in the graph editor, :data:`PAUSE` s apart).
The page notes ``performance.now()`` at mouseup and again once it has drawn the model that answers the edit (the
server's in-place edit, load, compile, ``check``'s assess, the sampled curves, the socket, the page's drawing),
in ``data-latency``; the table gives p50 / p95 / max. Target: p95 <= 50 ms.

The robot view: the page plays the animation (its playhead advancing, the server rendering the pose at each
time the page asks for, MuJoCo offscreen, JPEG) for ``--seconds``; frames received per second. Target: >= 15.

The studio runs in its own process, as a user runs it (``servotween studio FILE``); ``--in-process`` serves it
from a thread of this one instead (beside Playwright's client and the socket client below).

Also printed: the server's share of the latency (the same edit, answered over the socket without a browser),
the studio's own work per edit in this process (the edit with its check, and the model that answers it), and
the machine's load average while it ran.

Usage: python bench/bench_studio.py [--drags 40] [--seconds 5] [--in-process]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Iterator

import numpy as np

from servotween.controller.session.session import connect, load_robot
from servotween.controller.studio.server import Served, Studio
from _common import machine, print_rows

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

CHROMIUM = "/usr/bin/chromium"
PAUSE = 0.2
"""Seconds between two drags (the robot view of the last one is drawn meanwhile, as between a person's drags)."""
JOINTS = ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll", "gripper")


def animation(path: Path, keys: int = 30) -> None:
    """A 6-joint animation of ``keys`` keys, 0.25 s apart (7.25 s, about the demo's length); a few values beyond the
    arm's limits."""
    rng = np.random.default_rng(7)
    lines = ["# bench: 6 joints, 30 keys", "name: bench", "units: deg", "interpolation: pchip", "keyframes:"]
    for i in range(keys):
        pose = {j: float(rng.uniform(-60, 60)) for j in JOINTS}
        pose["gripper"] = float(rng.uniform(0, 50))
        if i % 10 == 5:
            pose["shoulder"] = 100.0                 # beyond max 95 deg: a violation to draw
        written = ", ".join(f"{j}: {v:.1f}" for j, v in pose.items())
        lines.append(f"  - t: {i * 0.25:g}\n    pose: {{{written}}}")
    path.write_text("\n".join(lines) + "\n")


def percentile(values: list[float], q: float) -> float:
    return float(np.percentile(values, q))


@contextlib.contextmanager
def studio_process(path: Path) -> Iterator[SimpleNamespace]:
    """``servotween studio PATH`` in its own process (the bundled arm); yields an object with its ``url``."""
    proc = subprocess.Popen([sys.executable, "-m", "servotween.controller.cli", "studio", str(path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        for line in proc.stdout:
            if line.startswith("studio: "):
                yield SimpleNamespace(url=line.split(" ", 1)[1].strip())
                break
        else:
            raise SystemExit(f"bench_studio: the studio did not start: {proc.stderr.read() if proc.stderr else ''}")
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(20)
        except subprocess.TimeoutExpired:
            proc.kill()


def server_latency(served: Served | SimpleNamespace, edits: int) -> list[float]:
    """Seconds from sending an edit over the socket to its model arriving (no browser)."""
    import aiohttp

    url = served.url.replace("http://", "ws://").replace("/?token=", "/ws?token=")
    origin = served.url.split("/?")[0]

    async def run() -> list[float]:
        out = []
        async with aiohttp.ClientSession() as http:
            async with http.ws_connect(url, origin=origin, max_msg_size=0) as ws:
                await ws.receive()                                   # the first model
                for k in range(edits):
                    value = 10.0 + (k % 2) * 5 + 0.01 * k          # a value the key has not had before
                    start = time.perf_counter()
                    await ws.send_str(json.dumps({"type": "edit", "id": 1000 + k, "edits": [
                        {"op": "value", "index": 12, "joint": "elbow", "value": value}]}))
                    while True:
                        msg = await ws.receive()
                        if msg.type == aiohttp.WSMsgType.TEXT and json.loads(msg.data).get("id") == 1000 + k:
                            break
                    out.append(time.perf_counter() - start)
        return out

    return asyncio.run(run())


def server_work(path: Path, edits: int) -> tuple[list[float], list[float]]:
    """The studio's own work per edit in this process, no socket (a fresh studio on ``path``, each edit a value
    the key has not had): seconds of the edit with its check (write, verify, load, compile, check's assess) and
    of the model that answers it (the scene and its JSON)."""
    config = load_robot("arm")
    studio = Studio(path, config, lambda: connect(config))
    edit, model = [], []
    for k in range(edits + 3):                          # the first three warm up, not counted
        start = time.perf_counter()
        studio.editor.apply([{"op": "value", "index": 12, "joint": "elbow", "value": 20.0 + (k % 2) * 5 + 0.01 * k}])
        middle = time.perf_counter()
        json.dumps(studio.model(k))
        end = time.perf_counter()
        if k >= 3:
            edit.append(middle - start)
            model.append(end - middle)
    studio.close()
    return edit, model


def drive(p, served: Served | SimpleNamespace, drags: int, seconds: float
          ) -> tuple[int, list[float], list[float], float]:
    """Drag the key in the browser, then play: (violation marks, latencies in s, robot view frames per second)."""
    browser = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                                args=["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                                      "--disable-component-update", "--disable-sync", "--no-first-run"])
    page = browser.new_page(viewport={"width": 1500, "height": 1000}, bypass_csp=True)
    page.goto(served.url)
    page.wait_for_selector("[data-graph] [data-joint=elbow][data-key='12']")
    # the page is up once its robot view shows (the server makes its renderer on the first view asked for,
    # 0.1-0.2 s of work): a person's first drag comes later than that
    page.wait_for_function("Number(document.querySelector('[data-view=robot]').dataset.frames || 0) >= 1")
    violations = page.locator("[data-violation]").count()
    latencies: list[float] = []
    drawing: list[float] = []
    for k in range(drags):
        key = page.locator("[data-graph] [data-joint=elbow][data-key='12']").bounding_box()
        x, y = key["x"] + key["width"] / 2, key["y"] + key["height"] / 2
        before = int(page.get_attribute("body", "data-latency-id") or 0)
        page.mouse.move(x, y)
        page.mouse.down()
        # down and up by turns, a pixel further each time: every drag gives the key a value it has not had (as a
        # person's drags do), so no check after a drag only finds what an earlier one computed
        page.mouse.move(x, y + (12 + k if k % 2 == 0 else -(12 + k)), steps=3)
        page.mouse.up()
        page.wait_for_function(f"Number(document.body.dataset.latencyId || 0) > {before}")
        page.wait_for_timeout(PAUSE * 1000)
        latencies.append(float(page.get_attribute("body", "data-latency")) / 1000.0)
        parse, draw = (float(page.get_attribute("body", f"data-{k}-ms") or 0) for k in ("parse", "draw"))
        drawing.append((parse + draw) / 1000.0)
    page.click("#fit")
    page.check("#loop")
    frames0 = int(page.get_attribute("[data-view=robot]", "data-frames") or 0)
    start = time.perf_counter()
    page.click("#play")
    page.wait_for_timeout(seconds * 1000)
    frames = int(page.get_attribute("[data-view=robot]", "data-frames") or 0) - frames0
    elapsed = time.perf_counter() - start
    page.click("#play")
    browser.close()
    return violations, latencies, drawing, frames / elapsed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--drags", type=int, default=40)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--in-process", action="store_true",
                        help="serve the studio from a thread of this process instead of its own process")
    args = parser.parse_args()
    if not shutil.which(CHROMIUM):
        print(f"bench_studio: no Chromium at {CHROMIUM} (apt-get install chromium)", file=sys.stderr)
        return 2
    from playwright.sync_api import sync_playwright

    print(machine())
    folder = Path(tempfile.mkdtemp(prefix="servotween-bench-studio-"))
    path = folder / "bench.yaml"
    animation(path)
    config = load_robot("arm")
    load_before = os.getloadavg()
    serving = (Served(Studio(path, config, lambda: connect(config))) if args.in_process
               else studio_process(path))
    with serving as served:
        with sync_playwright() as p:
            violations, latencies, drawing, fps = drive(p, served, args.drags, args.seconds)
        server = server_latency(served, max(10, args.drags // 2))
    load_after = os.getloadavg()
    work_edit, work_model = server_work(path, max(10, args.drags // 2))
    shutil.rmtree(folder, ignore_errors=True)
    ms = [x * 1e3 for x in latencies]
    sv = [x * 1e3 for x in server]
    dr = [x * 1e3 for x in drawing]
    print(f"animation: 6 joints, 30 keys, 7.25 s, {violations} violation marks; {args.drags} drags; robot view "
          f"{args.seconds:g} s of playing; the studio "
          f"{'in a thread of this process' if args.in_process else 'in its own process'}")
    print(f"load average (1 min) before {load_before[0]:.2f}, after {load_after[0]:.2f} on {os.cpu_count()} cores")
    print_rows([
        ("mouseup -> redrawn curves and violations, p50", f"{statistics.median(ms):.1f} ms", ""),
        ("mouseup -> redrawn curves and violations, p95", f"{percentile(ms, 95):.1f} ms", "<= 50 ms"),
        ("mouseup -> redrawn curves and violations, max", f"{max(ms):.1f} ms", ""),
        ("  of which the server (socket round trip), p50", f"{statistics.median(sv):.1f} ms", ""),
        ("  of which the server (socket round trip), p95", f"{percentile(sv, 95):.1f} ms", ""),
        ("  of which the page (parse and draw), p50", f"{statistics.median(dr):.1f} ms", ""),
        ("the studio's own work per edit, p50 / p95 (no socket):", "", ""),
        ("  the edit and its check", f"{statistics.median(work_edit) * 1e3:.1f} / "
                                     f"{percentile(work_edit, 95) * 1e3:.1f} ms", ""),
        ("  the model that answers it (scene, JSON)", f"{statistics.median(work_model) * 1e3:.1f} / "
                                                     f"{percentile(work_model, 95) * 1e3:.1f} ms", ""),
        ("robot view while playing", f"{fps:.1f} frames/s", ">= 15"),
    ], value_width=16)
    return 0


if __name__ == "__main__":
    sys.exit(main())
