"""The animation file the studio edits: its text, the edits made to it, undo and redo, saving, and the file on
disk changing under it.

The editor holds the file's text. Each batch of edits the page sends (one drag, one change in the side panel)
is applied to the text as in-place edits (:mod:`servotween.controller.document.edits.animation`), so saving keeps the
file's comments and layout; the edited text is loaded again with the project's loader and compiled, and a
batch whose result does not load (a time past its neighbour, an anticipation that does not fit its segment) is
refused with the loader's one-line error, the text left as it was. Undo and redo step through the texts of
the batches.

The disk: :attr:`Editor.disk` is the text last read from or written to the file. When the file changes on disk
(another program saved it) and there are no unsaved edits, its text is taken (an edit that can be undone);
with unsaved edits it is kept beside them as a :class:`Conflict` until the user chooses: take the file's
version (their own stays one undo away) or keep theirs (the next save overwrites the file). A save writes only
over the text the editor last saw on disk, so a change made meanwhile is never silently overwritten.

A bundled example is a read-only template: it is saved to a new file (never over an existing one), which
the editor then edits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Generic, Mapping, Protocol, TypeVar

from servotween.controller.document.edits import animation as edit
from servotween.controller.document.animation import Animation, parse_animation_text
from servotween.controller.document.bundled import bundled_name, shown
from servotween.controller.document.source import read_text
from servotween.controller.document.writer import write_retimed
from servotween.controller.errors import UserError

HISTORY = 500
"""Undo steps kept at most."""


class Loaded(Protocol):
    """What loading a text gives: at least the Animation it is."""

    @property
    def anim(self) -> Animation: ...


@dataclass(frozen=True)
class Parsed:
    """A text loaded by the project's loader alone."""

    anim: Animation


L = TypeVar("L", bound=Loaded)


@dataclass(frozen=True)
class Conflict:
    """The file changed on disk while the page had unsaved edits: its new text (and whether it loads)."""

    text: str
    error: str | None = None


class Editor(Generic[L]):
    """An animation file being edited.

    Args:
        path: the file.
        rate_hz: key times snap to multiples of ``1 / rate_hz`` s (the robot's control rate).
        load: (text, path) -> what the text is (its ``anim``, and what else the caller needs of it, e.g. its
            check), raising UserError when it is not a valid animation.

    Attributes:
        path: the file edited (a bundled template until it is saved elsewhere).
        text: the text as edited.
        disk: the text last read from or written to ``path``.
        loaded: what ``text`` is (it loads: every text the editor holds does).
        conflict: the file's new text on disk, kept while there are unsaved edits (None without one).
    """

    def __init__(self, path: str | Path, rate_hz: float, load: Callable[[str, Path], L]):
        self.path = Path(path)
        self.rate_hz = float(rate_hz)
        self._load = load
        self.text = self.disk = read_text(self.path)
        self.loaded: L = self._load(self.text, self.path)
        self._undo: list[str] = []
        self._redo: list[str] = []
        self.conflict: Conflict | None = None

    # ------------------------------------------------------------------------------------------ state
    @property
    def name(self) -> str:
        """How messages name the file (``demo.yaml (bundled)`` for a bundled one)."""
        return shown(self.path)

    @property
    def anim(self) -> Animation:
        """The animation the edited text is."""
        return self.loaded.anim

    @property
    def dirty(self) -> bool:
        """There are unsaved edits."""
        return self.text != self.disk

    @property
    def template(self) -> bool:
        """The file is a bundled example (a read-only template: saved to a new file)."""
        return bundled_name(self.path) is not None

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    # ------------------------------------------------------------------------------------------ editing
    def apply(self, edits: list[Mapping[str, Any]]) -> list[int]:
        """Apply one batch of edits (one undo step); see :func:`apply_edits` for the edits.

        Returns:
            per edit that adds a key, the index of the keyframe that holds it.

        Raises:
            UserError: a bad edit, or a result that does not load (nothing changes).
        """
        text, added = apply_edits(self.text, str(self.path), self.anim, edits, self.rate_hz)
        if text != self.text:
            self._undo.append(self._become(text))
            del self._undo[:-HISTORY]
            self._redo.clear()
        return added

    def undo(self) -> bool:
        """Go back one batch; False when there is none."""
        if not self._undo:
            return False
        self._redo.append(self._become(self._undo[-1]))
        self._undo.pop()
        return True

    def redo(self) -> bool:
        """Apply again the batch last undone; False when there is none."""
        if not self._redo:
            return False
        self._undo.append(self._become(self._redo[-1]))
        self._redo.pop()
        return True

    def _become(self, text: str) -> str:
        """Make ``text`` the edited text (it must load: UserError otherwise, nothing changed); the text before."""
        loaded = self._load(text, self.path)
        previous, self.text, self.loaded = self.text, text, loaded
        return previous

    # ------------------------------------------------------------------------------------------ the disk
    def save(self, to: str | Path | None = None) -> Path:
        """Write the text to the file (or, for a template, to ``to``: a new file, which is edited from then on).

        Raises:
            UserError: a template without ``to`` (or ``to`` exists), a conflict not yet resolved, the file
                changed on disk since it was last read, or it cannot be written.
        """
        if self.conflict is not None:
            raise UserError("the file changed on disk: take its version or keep yours before saving", self.name)
        if self.template or (to is not None and Path(to) != self.path):
            return self._save_as(to)
        try:
            now = read_text(self.path)
        except UserError:
            now = None                                   # deleted meanwhile: written again
        if now is not None and now != self.disk:
            self.conflict = Conflict(now, _load_error(self._load, now, self.path))
            raise UserError("the file changed on disk since it was read: take its version or keep yours",
                            self.name)
        _write(self.path, self.text, exclusive=False)
        self.disk = self.text
        return self.path

    def _save_as(self, to: str | Path | None) -> Path:
        if to is None or not str(to).strip():
            raise UserError(f"{self.name} is a bundled example, a read-only template: save it as a new file",
                            self.name)
        target = Path(to).expanduser()
        if target.suffix.lower() not in (".yaml", ".yml", ".json"):
            raise UserError("expected an animation file name ending in .yaml, .yml or .json", str(target))
        if (target.suffix.lower() == ".json") != (self.path.suffix.lower() == ".json"):
            raise UserError(f"keep the format of {self.path.name}: a {self.path.suffix} file", str(target))
        text = write_retimed(self.text, self.path, {}, target)      # a relative robot: still names its config
        loaded = self._load(text, target)
        _write(target, text, exclusive=True)
        self.path, self.text, self.disk, self.loaded = target, text, text, loaded
        self._undo.clear()
        self._redo.clear()
        return target

    def disk_changed(self, text: str) -> str:
        """The file on disk now holds ``text`` (another program saved it): taken when there are no unsaved
        edits, else kept as the :attr:`conflict`.

        Returns:
            ``same`` (it is what the editor has), ``reloaded``, ``conflict``, or ``invalid`` (it does not load;
            the editor keeps its text, and a save asks first).
        """
        if text == self.disk or (text == self.text and self.conflict is None):
            self.disk = text
            return "same"
        error = _load_error(self._load, text, self.path)
        if error is None and not self.dirty:
            self._undo.append(self._become(text))
            self._redo.clear()
            self.disk = text
            return "reloaded"
        self.conflict = Conflict(text, error)
        return "conflict" if error is None else "invalid"

    def take_disk(self) -> None:
        """Resolve the conflict with the file's version (the edits made here stay one undo away).

        Raises:
            UserError: the file's version does not load (keep yours, or fix the file).
        """
        if self.conflict is None:
            return
        if self.conflict.error is not None:
            raise UserError(f"the file's version does not load ({self.conflict.error}): keep yours, or fix the "
                            "file", self.name)
        text = self.conflict.text
        self._undo.append(self._become(text))
        self._redo.clear()
        self.disk, self.conflict = text, None

    def keep_mine(self) -> None:
        """Resolve the conflict with the edits made here: the next save overwrites the file's version."""
        if self.conflict is not None:
            self.disk, self.conflict = self.conflict.text, None


def parsed(text: str, path: Path) -> Parsed:
    """The default ``load``: the project's loader alone."""
    return Parsed(parse_animation_text(text, path))


def _load_error(load: Callable[[str, Path], Loaded], text: str, path: Path) -> str | None:
    try:
        load(text, path)
    except UserError as e:
        return str(e)
    return None


def _write(path: Path, text: str, exclusive: bool) -> None:
    """Write ``text`` (UTF-8, its line breaks as they are); ``exclusive``: never over an existing file."""
    try:
        with open(path, "x" if exclusive else "w", encoding="utf-8", newline="") as f:
            f.write(text)
    except FileExistsError:
        raise UserError("exists: choose another name (nothing is overwritten)", str(path)) from None
    except OSError as e:
        raise UserError(f"cannot write: {e.strerror or e}", str(path)) from None


# ------------------------------------------------------------------------------------------------- edits
EDITS = ("time", "value", "ease", "method", "tangent", "anticipate", "add", "delete")
"""The edits a batch may hold (``op``)."""


def apply_edits(text: str, name: str, anim: Animation, edits: list[Mapping[str, Any]], rate_hz: float
                ) -> tuple[str, list[int]]:
    """``text`` with a batch of edits applied (the result not yet loaded).

    Each edit is a mapping with ``op`` and, by op (``index``: a keyframe's position in the file's list, as the
    batch found it; times in s on the animation's time line, after ``timing``; values in file units):

    - ``time``: ``index``, ``time`` (snapped to the control rate; with ``timing``, the file's time that it maps
      to ``time``);
    - ``value``: ``index``, ``joint``, ``value``;
    - ``ease``, ``method``, ``tangent``: ``index``, ``joint`` and the new ``ease`` / ``method`` / ``tangent``
      (null removes it);
    - ``anticipate``: ``index``, ``anticipate`` (``{amount, time}`` or null);
    - ``add``: ``joint``, ``time``, ``value``;
    - ``delete``: ``index``, ``joint``.

    Deletes run after the other edits (from the last keyframe back), adds last, so indices stay those the batch
    was made with.

    Raises:
        UserError: an edit that is not one of these, or that names a keyframe or joint the file does not have.
    """
    if not isinstance(edits, list) or not edits:
        raise UserError("expected a list of edits")
    for e in edits:
        if not isinstance(e, Mapping) or e.get("op") not in EDITS:
            raise UserError(f"expected an edit with op one of {', '.join(EDITS)}, got {e!r}")
    order = {"delete": 1, "add": 2}
    batch = sorted(edits, key=lambda e: (order.get(e["op"], 0), -_index(e, anim) if e["op"] == "delete" else 0))
    added = []
    for e in batch:
        op = e["op"]
        if op == "add":
            text, at = edit.add_key(text, name, _joint(e), _time(e, anim, rate_hz), _number(e, "value"))
            added.append(at)
            continue
        index = _index(e, anim)
        if op == "time":
            text = edit.set_key_time(text, name, index, _time(e, anim, rate_hz))
        elif op == "anticipate":
            text = edit.set_anticipate(text, name, index, _anticipate(e.get("anticipate")))
        else:
            joint = _joint(e, anim.keyframes[index].pose)
            if op == "value":
                text = edit.set_pose_value(text, name, index, joint, _number(e, "value"))
            elif op == "ease":
                text = edit.set_ease(text, name, index, joint, _named(e, "ease", ("type", "curve")))
            elif op == "method":
                text = edit.set_interpolation(text, name, index, joint, _named(e, "method", None))
            elif op == "tangent":
                text = edit.set_tangent(text, name, index, joint, _tangent(e.get("tangent")))
            else:
                text = edit.delete_key(text, name, index, joint)
    return text, added


def snap(t: float, rate_hz: float) -> float:
    """``t`` (s) on the control grid: the nearest multiple of ``1 / rate_hz``, at least 0."""
    return max(0.0, round(t * rate_hz) / rate_hz)


def _time(e: Mapping[str, Any], anim: Animation, rate_hz: float) -> float:
    """An edit's ``time`` as the file's key time: through ``timing`` back to the file's time line, snapped."""
    t = _number(e, "time")
    if anim.timing is not None:
        t = float(anim.timing.unwarp(t))
    return snap(t, rate_hz)


def _number(e: Mapping[str, Any], field: str) -> float:
    value = e.get(field)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise UserError(f"{e.get('op')}: expected a number for {field}, got {value!r}")
    return float(value)


def _anticipate(value: Any) -> dict[str, float] | None:
    if value is None:
        return None
    if not isinstance(value, Mapping) or set(value) != {"amount", "time"}:
        raise UserError(f"anticipate: expected {{amount, time}} or null, got {value!r}")
    return {k: _number(value, k) for k in ("amount", "time")}


def _tangent(value: Any) -> float | list[float] | None:
    if value is None:
        return None
    if isinstance(value, list) and len(value) == 2:
        return [_number({"tangent": v}, "tangent") for v in value]
    return _number({"tangent": value}, "tangent")


def _named(e: Mapping[str, Any], field: str, keys: tuple[str, ...] | None) -> Any:
    """An ease or a method as the page sends it: null, a name, or a mapping of names and numbers (an ease's
    ``type`` and ``curve``; a method's ``method`` and options). What it names is the loader's to check."""
    value = e.get(field)
    plain = (str, int, float)
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, Mapping) and all(isinstance(k, str) and isinstance(v, plain) and not isinstance(v, bool)
                                          for k, v in value.items()) and (keys is None or set(value) <= set(keys)):
        return dict(value)
    raise UserError(f"{field}: expected a name, a mapping or null, got {value!r}")


def _index(e: Mapping[str, Any], anim: Animation) -> int:
    i = e.get("index")
    if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(anim.keyframes):
        raise UserError(f"{e.get('op')}: expected a keyframe index from 0 to {len(anim.keyframes) - 1}, got {i!r}")
    return i


def _joint(e: Mapping[str, Any], pose: Mapping[str, float] | None = None) -> str:
    joint = e.get("joint")
    if not isinstance(joint, str) or (pose is not None and joint not in pose):
        where = f" (this keyframe poses {', '.join(pose)})" if pose is not None else ""
        raise UserError(f"{e.get('op')}: expected a joint the keyframe poses{where}, got {joint!r}")
    return joint
