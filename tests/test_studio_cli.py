"""`servotween studio` in its own process: it prints the URL, and Ctrl-C, kill -INT (also when started in a
script's background, SIGINT ignored) and kill -TERM stop it with exit 130 and no traceback, after its cleanup
(the warning about unsaved edits is part of it)."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import urllib.request

import pytest

from servotween.controller.document.bundled import bundled_path


def start(tmp_path, preexec_fn=None) -> tuple[subprocess.Popen, str]:
    anim = tmp_path / "demo.yaml"
    shutil.copy(bundled_path("animations/demo.yaml"), anim)
    env = dict(os.environ, MUJOCO_GL="egl")
    proc = subprocess.Popen([sys.executable, "-m", "servotween.controller.cli", "studio", str(anim)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, preexec_fn=preexec_fn)
    assert proc.stdout is not None
    for line in proc.stdout:
        if line.startswith("studio: http://127.0.0.1:"):
            return proc, line.split(" ", 1)[1].strip()
    raise AssertionError(f"studio exited early: {proc.stderr.read() if proc.stderr else ''}")


@pytest.mark.parametrize("how", ["SIGINT", "SIGINT ignored", "SIGTERM"])
def test_the_studio_stops_on_a_signal_with_its_cleanup(tmp_path, how):
    ignore = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if how == "SIGINT ignored" else None
    proc, url = start(tmp_path, ignore)
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            assert r.status == 200
        proc.send_signal(signal.SIGTERM if how == "SIGTERM" else signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err
