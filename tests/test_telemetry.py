"""Telemetry CSV: the documented header, config units, whole rows after a crash, no silent overwrite."""

from __future__ import annotations


import numpy as np
import pytest

from servotween.controller.engine.backend import BackendError
from servotween.controller.errors import UserError
from servotween.controller.engine.runner import LoopSettings, run
from servotween.controller.engine.telemetry import TelemetryWriter
from servotween.controller.output import open_output
from servotween.controller.terms import unit_factors

from _telemetry import read_telemetry
from _fakes import JOINTS, FakeBackend, pipeline


def read(path):
    header, rows, _ = read_telemetry(path)
    return header, rows


def writer(path, joints=JOINTS, units="deg", force=False, **kwargs):
    return TelemetryWriter(open_output(path, force, "telemetry", binary=True), joints, units, **kwargs)


def test_header_and_rows_follow_spec_in_config_units(tmp_path):
    path = tmp_path / "t.csv"
    backend = FakeBackend()
    stats = run(backend, pipeline(1.0), LoopSettings(100), telemetry=writer(path))
    header, rows = read(path)
    assert header == ["time", "late_ms", "base.target", "base.cmd", "base.meas", "elbow.target", "elbow.cmd",
                      "elbow.meas", "lift.target", "lift.cmd", "lift.meas"]
    assert rows.shape == (stats.ticks, 11)
    np.testing.assert_allclose(rows[:, 0], np.arange(1, stats.ticks + 1) / 100, atol=1e-6)
    np.testing.assert_allclose(rows[:, 1], 0.0)
    goals = np.array(backend.goals[1:])                      # goals[0] is the latched start pose
    np.testing.assert_allclose(rows[:, 3], np.degrees(goals[:, 0]), atol=1e-4)
    assert rows[-1, 3] == pytest.approx(30.0) and rows[-1, 6] == pytest.approx(-45.0)   # degrees
    # slide joint: metres (the blend-in takes the lift from 0 to its held 0.05 m)
    assert np.all((rows[:, 9] >= 0) & (rows[:, 9] <= 0.05 + 1e-9)) and rows[-1, 9] == pytest.approx(0.05)
    assert rows[0, 10] == 0.0 and rows[-1, 10] == pytest.approx(0.05, abs=1e-6)


def test_radian_config_writes_radians():
    factors, names = unit_factors(["hinge", "slide"], "rad")
    assert factors.tolist() == [1.0, 1.0] and names == ("rad", "m")


def test_file_is_complete_after_a_backend_error_mid_run(tmp_path):
    path = tmp_path / "crash.csv"
    with pytest.raises(BackendError):
        run(FakeBackend(fail_after=251), pipeline(5.0), LoopSettings(100), telemetry=writer(path))
    text = path.read_text()
    assert text.endswith("\n")
    lines = text.splitlines()
    assert len(lines) == 1 + 249                             # header + every tick before the failing one
    assert {len(line.split(",")) for line in lines} == {12}


def test_rows_reach_the_disk_about_once_a_second_in_whole_rows(tmp_path):
    path = tmp_path / "t.csv"
    w = writer(path, JOINTS[:1], flush_every=1.0)
    z = np.zeros(1)
    for k in range(1, 151):
        w.write(k / 100, 0.0, z, z, z)
        if k == 99:
            assert path.read_text().count("\n") == 1          # only the header so far
    assert path.read_text().count("\n") == 1 + 100             # flushed at t = 1.00 s
    w.close()
    w.close()
    assert path.read_text().count("\n") == 1 + 150


def test_existing_file_needs_force(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("keep me\n")
    with pytest.raises(UserError) as e:
        writer(path)
    assert str(path) in str(e.value) and "--force" in str(e.value)
    assert path.read_text() == "keep me\n"
    writer(path, force=True).close()
    assert path.read_text().startswith("time,late_ms,")
