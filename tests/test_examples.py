"""The bundled examples: each names its robot (`robot:`), passes `check` on it (except the one built to show
violations) and plays on it in lock-step without the safety filter having to step in, without --robot."""

from __future__ import annotations

from pathlib import Path

import pytest

from servotween.controller.cli.main import main
from servotween.controller.document.animation import load_animation

ANIMATIONS = Path(__file__).resolve().parents[1] / "configs" / "animations"
EXAMPLES = sorted(p for p in ANIMATIONS.iterdir() if p.suffix in (".yaml", ".json"))
VIOLATION_DEMO = "violation_demo.yaml"
"""The one example built to fail `check` (named so)."""


def robot_of(path: Path) -> str:
    """The robot an example is written for: its `robot:` (a bundled robot's name)."""
    robot = load_animation(path).robot
    assert robot is not None, f"{path.name} names no robot (robot: arm)"
    return robot.text


def test_one_example_at_most_is_built_to_fail():
    assert [p.name for p in EXAMPLES if "violation" in p.name] == [VIOLATION_DEMO]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_passes_check_on_its_robot_and_plays_unfiltered(path, capsys):
    robot = robot_of(path)
    assert robot in ("arm", "head")
    code = main(["check", str(path)])               # on the robot it names
    out = capsys.readouterr().out
    violation = path.name == VIOLATION_DEMO
    assert code == (1 if violation else 0), out
    assert (" limit violation" in out) == violation and f"on {robot} (" in out
    if violation:                                   # play refuses it as check does; --clamp plays it
        assert main(["play", str(path), "--fast"]) == 1
        capsys.readouterr()
    assert main(["play", str(path), "--fast"] + (["--clamp"] if violation else [])) == 0
    played, err = capsys.readouterr()
    if not violation:                               # feasible as written: the filter never steps in
        assert "warning" not in err, err
    assert "live tuning" not in played              # --fast: nothing is watched (a lock-step run ends first)
