"""docs/robots.md says what the bundled robots do: each joint's axis, which way a positive angle turns its
link, where a small turn moves the tool point, the MJCF range and the config's limits. Every one of those
table cells is checked here against the models (MuJoCo's forward kinematics) and the configs, so the page
cannot go stale; and its pictures exist, small."""

from __future__ import annotations

import math
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml
from PIL import Image

from servotween.sim.mjcf import load_model

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "robots.md"
SIGNED = {"+": 1.0, "−": -1.0, "-": -1.0}
AXES = "xyz"


def tables() -> dict[str, dict[str, dict[str, str]]]:
    """robot ("arm", "head") -> joint -> column heading -> cell, from the doc's tables."""
    out: dict[str, dict[str, dict[str, str]]] = {}
    robot = None
    header: list[str] = []
    for line in DOC.read_text().splitlines():
        heading = re.match(r"## The (\w+)", line)
        if heading:
            robot, header = heading.group(1), []
        elif line.startswith("|") and robot is not None:
            cells = [c.strip() for c in line.strip("|").split("|")]
            if not header:
                header = cells
            elif not set(cells[0]) <= {"-"}:
                out.setdefault(robot, {})[cells[0]] = dict(zip(header, cells))
    return out


def vector(text: str) -> np.ndarray:
    """``+z`` / ``−x`` as a unit vector."""
    v = np.zeros(3)
    v[AXES.index(text[1])] = SIGNED[text[0]]
    return v


def tool_point(model: mujoco.MjModel, data: mujoco.MjData, robot: str) -> np.ndarray:
    """The arm's grip point (midway between the finger and the jaw), the head's nose."""
    names = ("finger", "jaw") if robot == "arm" else ("nose",)
    return np.mean([data.geom_xpos[model.geom(n).id] for n in names], axis=0)


def at(model: mujoco.MjModel, joint: int, degrees: float) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[model.jnt_qposadr[joint]] = math.radians(degrees)
    mujoco.mj_forward(model, data)
    return data


def degrees_range(text: str) -> tuple[float, ...]:
    lo, hi = re.match(r"([−-]?[\d.]+)…([−-]?[\d.]+)°", text).groups()
    return tuple(float(x.replace("−", "-")) for x in (lo, hi))


DOCUMENTED = tables()


def test_the_doc_has_a_row_for_every_joint_of_both_robots():
    for robot in ("arm", "head"):
        model, _ = load_model(f"builtin:{robot}")
        assert list(DOCUMENTED[robot]) == [model.joint(j).name for j in range(model.njnt)]


@pytest.mark.parametrize("robot, joint", [(r, j) for r, rows in DOCUMENTED.items() for j in rows])
def test_each_documented_direction_is_what_the_model_does(robot, joint):
    row = DOCUMENTED[robot][joint]
    model, _ = load_model(f"builtin:{robot}")
    j = model.joint(joint).id
    zero, turned = at(model, j, 0.0), at(model, j, 10.0)

    # the axis, in the world at the zero pose
    np.testing.assert_allclose(zero.xaxis[j], vector(row["axis"]), atol=1e-12)

    # "+a → +b": the moving link's a direction turns toward b
    a, b = (vector(t) for t in re.fullmatch(r"`(\S\w) → (\S\w)`", row["+ turns the link"]).groups())
    body = model.jnt_bodyid[j]
    moved = turned.xmat[body].reshape(3, 3) @ a - zero.xmat[body].reshape(3, 3) @ a
    assert np.argmax(np.abs(moved)) == np.argmax(np.abs(b)) and moved @ b > 0

    # the tool point's displacement for +10°, to the 0.1 mm the table gives, largest component first
    shift = (tool_point(model, turned, robot) - tool_point(model, zero, robot)) * 1000.0     # mm
    cell = row["the tool point moves"]
    if cell == "`0`":
        np.testing.assert_allclose(shift, 0.0, atol=1e-9)
    else:
        listed = re.findall(r"([+−])([xyz]) ([\d.]+) mm", cell)
        expected = np.zeros(3)
        for sign, axis, mm in listed:
            expected[AXES.index(axis)] = SIGNED[sign] * float(mm)
        np.testing.assert_allclose(shift, expected, atol=0.051)
        sizes = [float(mm) for _, _, mm in listed]
        assert sizes == sorted(sizes, reverse=True)


@pytest.mark.parametrize("robot, joint", [(r, j) for r, rows in DOCUMENTED.items() for j in rows])
def test_each_documented_range_and_limit_is_the_models_and_the_configs(robot, joint):
    row = DOCUMENTED[robot][joint]
    model, _ = load_model(f"builtin:{robot}")
    np.testing.assert_allclose(degrees_range(row["range"]), np.degrees(model.jnt_range[model.joint(joint).id]))
    config = yaml.safe_load((ROOT / "configs" / "robots" / f"{robot}.yaml").read_text())
    limits = config["joints"][joint]["limits"]
    cell = row[f"limits ({robot}.yaml)"]
    assert degrees_range(cell) == (limits["min"], limits["max"])
    velocity, acceleration = re.search(r", ([\d.]+) °/s, ([\d.]+) °/s²$", cell).groups()
    assert (float(velocity), float(acceleration)) == (limits["velocity"], limits["acceleration"])


def test_the_pictures_are_there_small_and_linked():
    text = DOC.read_text()
    pictures = re.findall(r"!\[[^\]]+\]\(([^)]+\.png)\)", text)
    assert sorted(pictures) == ["robots/arm_joints.png", "robots/arm_zero.png", "robots/head_joints.png",
                                "robots/head_zero.png"]
    for picture in pictures:
        path = DOC.parent / picture
        assert path.stat().st_size < 80_000
        with Image.open(path) as img:
            assert img.size[0] <= 720 and img.size[1] <= 360
    assert "(docs/robots.md)" in (ROOT / "README.md").read_text()
