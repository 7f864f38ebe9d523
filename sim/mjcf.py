"""Find and load an MJCF model: the bundled robots or a user's file, with errors a user can act on."""

from __future__ import annotations

import os
import re
from pathlib import Path

import mujoco

from servotween.controller.errors import UserError

MODELS_DIR = Path(__file__).with_name("models")
BUILTIN = {"arm": "arm.xml", "head": "head.xml"}
"""Bundled models: ``builtin`` and ``builtin:arm`` are the 6-joint arm, ``builtin:head`` the 3-joint neck."""

_LINE = re.compile(r"\bline(?: number=| )(\d+)", re.IGNORECASE)
_TINYXML = re.compile(r"Error=(XML_\w+)")
_TINYXML_NAME = re.compile(r"name=(\S+)")


def resolve_model(model: str | os.PathLike, relative_to: str | os.PathLike | None = None) -> Path:
    """The MJCF file a robot config's ``sim.model`` names.

    Args:
        model: ``builtin``, ``builtin:NAME`` (a key of :data:`BUILTIN`), or a file path.
        relative_to: directory a relative path is taken from (the robot config's directory); default the cwd.

    Raises:
        UserError: unknown builtin name or missing file.
    """
    text = os.fspath(model)
    if text == "builtin" or text.startswith("builtin:"):
        name = text.partition(":")[2] or "arm"
        if name not in BUILTIN:
            known = ", ".join(["builtin"] + [f"builtin:{k}" for k in BUILTIN])
            raise UserError(f"unknown bundled model {text!r}; expected one of {known}")
        return MODELS_DIR / BUILTIN[name]
    path = Path(text).expanduser()
    if relative_to is not None and not path.is_absolute():
        path = Path(relative_to) / path
    if not path.is_file():
        raise UserError(f"MJCF model file not found: {path}", file=text)
    return path


def load_model(model: str | os.PathLike, relative_to: str | os.PathLike | None = None) -> tuple[mujoco.MjModel, Path]:
    """Compile the MJCF that ``model`` names (see :func:`resolve_model`); returns the model and its path.

    Raises:
        UserError: missing file, or MuJoCo rejected the XML; ``file`` is the model path and ``line`` the line
            MuJoCo names, when it names one.
    """
    path = resolve_model(model, relative_to)
    try:
        return mujoco.MjModel.from_xml_path(str(path)), path
    except ValueError as exc:  # MuJoCo reports every parse and compile error as ValueError
        raise mujoco_error(str(exc), str(path)) from None


def mujoco_error(text: str, file: str | None) -> UserError:
    """A one-line UserError from MuJoCo's multi-line XML/compiler message, with its line number pulled out."""
    match = _LINE.search(text)
    line = int(match.group(1)) if match else None
    syntax = _TINYXML.search(text)
    if syntax:  # tinyxml2: "XML parse error 14:\nError=XML_ERROR_MISMATCHED_ELEMENT ... Line number=2: ..."
        what = syntax.group(1).removeprefix("XML_ERROR_").lower().replace("_", " ")
        near = _TINYXML_NAME.search(text)
        message = f"XML syntax error: {what}" + (f" (element <{near.group(1)}>)" if near else "")
    else:  # "XML Error: Schema violation: ...\nElement 'joint', line 4"
        parts = [_LINE.sub("", ln).strip(" ,:") for ln in text.splitlines()]
        message = "; ".join(p for p in parts if p)
        message = re.sub(r"^(XML Error|Error)\s*:\s*", "", message)
    return UserError(f"invalid MJCF: {message}", file=file, line=line)
