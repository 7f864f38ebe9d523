"""``servotween config``: the bundled robots, and an editable copy of one.

Where bundled files live and how they are named: :mod:`servotween.controller.document.bundled`. They are
read-only templates: they live
wherever servotween is installed, so editing one changes the installation (and is lost on reinstall).
``config NAME -o FILE`` writes a copy to edit, tune live and store ``identify --write`` results in: the
template's text as it is (its comments included) under a first comment line saying where it came from; without
``-o`` the copy goes to standard output. Without NAME it lists the bundled robots; an unknown NAME is a one-line
error listing them. The copy must work from its new place: it is parsed there before it is written, and must
name the same MJCF model as the template (``builtin`` models are valid anywhere; a path relative to the
template's folder would not be).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from servotween.controller.document.bundled import DEFAULT_ROBOT, ROBOTS, bundled_path, bundled_robots
from servotween.controller.document.config import load_robot_config, parse_robot_config
from servotween.controller.document.source import Field, Mark, parse_text, read_text, suggest
from servotween.controller.errors import EXIT_OK, UserError
from servotween.controller.output import claim_output, open_output
from servotween.controller.version import version

def add_arguments(s: argparse.ArgumentParser) -> None:
    s.add_argument("name", nargs="?", help="a bundled robot: arm, head (without: list them)")
    s.add_argument("-o", "--output", metavar="FILE", help="where to write the copy (default: standard output)")
    s.add_argument("--force", action="store_true", help="overwrite an existing output file")


def run(args: argparse.Namespace) -> int:
    """`servotween config [NAME] [-o FILE] [--force]` (module docstring)."""
    names = bundled_robots()
    if args.name is None:
        if args.output:
            raise UserError("config: -o needs the bundled robot to copy: servotween config NAME -o FILE; "
                            f"bundled robots: {', '.join(names)}")
        print(listing(names), end="")
        return EXIT_OK
    if args.name not in names:
        raise UserError(f"config: no bundled robot {args.name!r}{suggest(args.name, names)}; bundled robots: "
                        f"{', '.join(names)}")
    if args.output:
        claim_output(args.output, args.force, "robot config")
    destination = Path(args.output) if args.output else Path.cwd() / f"{args.name}.yaml"
    text = copy_text(args.name, destination)
    if not args.output:
        sys.stdout.write(text)
        return EXIT_OK
    with open_output(args.output, args.force, "robot config") as f:
        f.write(text)
    print(f"wrote {args.output}: an editable copy of robot {args.name!r} (bundled); use it with --robot "
          f"{args.output} (live tuning watches it while playing)")
    return EXIT_OK


def copy_text(name: str, destination: Path) -> str:
    """The text of an editable copy of bundled robot ``name`` to be written at ``destination``: a first comment
    line saying where it came from, then the template as it is.

    Raises:
        UserError: the copy would not name the template's MJCF model from its new place.
    """
    template = bundled_path(f"{ROBOTS}/{name}.yaml")
    body = read_text(template)
    text = (f"# An editable copy of servotween's bundled robot {name!r} (servotween {version()}), written by "
            f"`servotween config {name}`.\n" + body)
    value = parse_text(text, str(destination))
    copy = parse_robot_config(Field(value, getattr(value, "mark", Mark(str(destination), 1, 1))), destination)
    if copy.sim.model != load_robot_config(template).sim.model:
        raise UserError(f"config: the bundled robot {name!r} names its MJCF model by a path relative to its own "
                        f"folder (sim.model), which a copy elsewhere would not find; copy the model too")
    return text


def listing(names: tuple[str, ...]) -> str:
    """The bundled robots, one a line: name, joints, backend and model; then how to copy one."""
    default = Path(DEFAULT_ROBOT).stem
    rows = []
    for name in names:
        config = load_robot_config(bundled_path(f"{ROBOTS}/{name}.yaml"))
        joints = f"{len(config.joints)} joints: {', '.join(config.joint_names)}"
        where = f"simulated ({config.sim.model})" if config.backend == "sim" else config.backend
        rows.append(f"  {name:<{max(map(len, names))}}  {joints}; {where}{' (the default)' if name == default else ''}")
    return ("bundled robots (read-only templates):\n" + "\n".join(rows)
            + "\nservotween config NAME -o FILE writes an editable copy; use it with --robot FILE\n")


