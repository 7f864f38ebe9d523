"""Files shipped with servotween (robot configs, example animations): where they are and how messages name them.

Bundled files live wherever servotween is installed (site-packages, or ``configs/`` of an editable checkout).
They are read-only templates: nothing writes to them, live tuning does not watch a bundled robot config, and
no message shows their installed path (:func:`shown`: ``arm.yaml (bundled)``). ``servotween config NAME -o
FILE`` writes an editable copy.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

DEMO_ANIMATION = "animations/demo.yaml"
"""The bundled demo (``servotween demo``)."""
DEFAULT_ROBOT = "robots/arm.yaml"
"""The robot a command uses when neither ``--robot`` nor the animation names one."""
ROBOTS = "robots"
"""Folder of the bundled robot configs: ``robots/NAME.yaml`` is the robot ``--robot NAME`` (or ``robot: NAME`` in
an animation) names."""


def roots() -> list[Path]:
    """Where bundled files may live: the installed package ``servotween.configs``, then ``configs/`` of the
    source tree this module lives in (an editable checkout)."""
    found = []
    try:
        spec = importlib.util.find_spec("servotween.configs")      # where it is, without importing it
    except ModuleNotFoundError:
        spec = None
    if spec is not None and spec.origin is not None:
        installed = Path(spec.origin).parent
        if installed.is_dir():                 # a package on the file system (not inside a zip)
            found.append(installed)
    found.append(Path(__file__).resolve().parents[2] / "configs")
    return found


def bundled_path(relative: str) -> Path:
    """The path of a bundled file, e.g. ``robots/arm.yaml``.

    Raises:
        FileNotFoundError: neither the installed package nor the source tree has it (a broken installation).
    """
    for root in roots():
        candidate = root / relative
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"bundled file {relative!r} is missing from the servotween installation")


def bundled_robots() -> tuple[str, ...]:
    """Short names of the bundled robot configs (``arm``, ``head``), sorted."""
    for root in roots():
        folder = root / ROBOTS
        if folder.is_dir():
            return tuple(sorted(p.stem for p in folder.glob("*.yaml")))
    return ()


def bundled_name(path: str | Path) -> str | None:
    """The file name of a bundled file at ``path`` (``arm.yaml``, ``demo.yaml``), or None for any other file."""
    try:
        resolved = Path(path).resolve()
    except (OSError, RuntimeError):
        return None
    for root in roots():
        try:
            resolved.relative_to(root.resolve())
        except (ValueError, OSError):
            continue
        return resolved.name
    return None


def bundled_robot_name(path: str | Path) -> str | None:
    """The short name of a bundled robot config at ``path`` (``arm``), or None for any other file."""
    try:
        resolved = Path(path).resolve()
    except (OSError, RuntimeError):
        return None
    for root in roots():
        if resolved.parent == (root / ROBOTS).resolve() and resolved.suffix == ".yaml":
            return resolved.stem
    return None


def shown(path: str | Path) -> str:
    """How messages name a file: ``arm.yaml (bundled)`` for a bundled one (never its installed path), else the
    path as given."""
    name = bundled_name(path)
    return f"{name} (bundled)" if name is not None else str(path)


def find_robot(value: str, folder: str | Path | None = None) -> Path | None:
    """What a robot reference names: the file ``value`` (relative to ``folder`` when given, else to the working
    directory), else the bundled config of that short name; None when it is neither.

    A file wins over a bundled name (``arm`` is ``./arm`` when there is such a file)."""
    candidate = Path(value).expanduser()
    if folder is not None and not candidate.is_absolute():
        candidate = Path(folder) / candidate
    if candidate.is_file():
        return candidate
    if value in bundled_robots():
        return bundled_path(f"{ROBOTS}/{value}.yaml")
    return None
