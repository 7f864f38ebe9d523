"""Malformed documents never give a traceback: loading succeeds or raises a one-line UserError naming the file."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from servotween.controller.document.animation import load_animation
from servotween.controller.document.compile import compile_animation
from servotween.controller.document.config import PlaybackSettings, load_robot_config, reload_playback
from servotween.controller.errors import UserError

FUZZ = settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])

ANIMATION = yaml.safe_load((Path(__file__).parent / "data" / "example_wave.yaml").read_text())
CONFIG = yaml.safe_load((Path(__file__).resolve().parent.parent / "configs" / "robots" / "arm.yaml").read_text())

NAMES = ["name", "units", "interpolation", "joints", "keyframes", "rotations", "t", "pose", "ease", "tangent",
         "method", "tension", "boundary", "type", "curve", "quat", "euler", "order", "keys", "backend",
         "rate_hz", "sim", "model", "dynamixel", "baudrate", "protocol", "id", "limits", "min", "max",
         "velocity", "acceleration", "playback", "speed", "base", "elbow", "cubic_spline", "in_out"]

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**20, 10**20),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(NAMES), st.text(max_size=8))
trees = st.recursive(
    scalars,
    lambda children: st.one_of(st.lists(children, max_size=4),
                               st.dictionaries(st.one_of(st.sampled_from(NAMES), scalars), children, max_size=4)),
    max_leaves=25)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def check_all_loaders(path: Path) -> None:
    """Every loader either returns or raises a UserError that is one line and names the file."""
    for load in (load_animation, load_robot_config):
        try:
            doc = load(path)
            if load is load_animation:     # what loads must also compile, or fail as cleanly
                motion = compile_animation(doc)
                assert np.all(np.isfinite(motion.sample(np.linspace(*motion.span, 7))))
        except UserError as e:
            text = str(e)
            assert "\n" not in text and "\r" not in text, text
            assert text.startswith(str(path)), text
    _, error = reload_playback(path, PlaybackSettings())
    assert error is None or (str(error).startswith(str(path)) and "\n" not in str(error))


def dump(value, as_json: bool) -> str:
    if as_json:
        return json.dumps(value, allow_nan=True, default=str)
    return yaml.safe_dump(value, default_flow_style=None, allow_unicode=True)


def _write(workdir: Path, text: str | bytes, suffix: str) -> Path:
    path = workdir / f"doc{suffix}"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
    return path


@FUZZ
@given(tree=trees, as_json=st.booleans())
def test_random_trees(workdir, tree, as_json):
    check_all_loaders(_write(workdir, dump(tree, as_json), ".json" if as_json else ".yaml"))


def _paths(value, prefix=()):
    """Every (path, container) in a document, for mutation."""
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _paths(v, prefix + (i,))


def _mutate(doc, data) -> object:
    doc = copy.deepcopy(doc)
    for _ in range(data.draw(st.integers(1, 3))):
        paths = list(_paths(doc))
        path = data.draw(st.sampled_from(paths))
        if not path:
            continue
        parent = doc
        for p in path[:-1]:
            parent = parent[p]
        action = data.draw(st.sampled_from(["replace", "delete", "insert"]))
        if action == "replace":
            parent[path[-1]] = data.draw(trees)
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[data.draw(st.sampled_from(NAMES))] = data.draw(trees)
        else:
            parent.insert(path[-1], data.draw(trees))
    return doc


@FUZZ
@given(data=st.data(), which=st.sampled_from(["animation", "config"]), as_json=st.booleans())
def test_mutated_valid_documents(workdir, data, which, as_json):
    doc = _mutate(ANIMATION if which == "animation" else CONFIG, data)
    check_all_loaders(_write(workdir, dump(doc, as_json), ".json" if as_json else ".yaml"))


@FUZZ
@given(cut=st.floats(0, 1), which=st.sampled_from(["animation", "config"]), as_json=st.booleans())
def test_truncated_documents(workdir, cut, which, as_json):
    text = dump(ANIMATION if which == "animation" else CONFIG, as_json)
    check_all_loaders(_write(workdir, text[: int(len(text) * cut)], ".json" if as_json else ".yaml"))


@FUZZ
@given(text=st.text(max_size=200), suffix=st.sampled_from([".yaml", ".json"]))
def test_random_text(workdir, text, suffix):
    check_all_loaders(_write(workdir, text, suffix))


@FUZZ
@given(blob=st.binary(max_size=200), suffix=st.sampled_from([".yaml", ".json"]))
def test_binary_garbage(workdir, blob, suffix):
    check_all_loaders(_write(workdir, blob, suffix))


@FUZZ
@given(text=st.lists(st.sampled_from(list("[]{}:,-&*!|>'\"#%@` \n\t?<=~0.e") + NAMES), max_size=40).map("".join))
def test_yaml_punctuation(workdir, text):
    check_all_loaders(_write(workdir, text, ".yaml"))


numbers = st.one_of(st.floats(allow_nan=False, allow_infinity=False), st.integers(-10**6, 10**6),
                    st.sampled_from([0, 1e-300, -1e-300, 1e300, -1e300, 1e-12, 5e-324]))


def _renumber(doc, data):
    """The document with every number replaced: the structure stays valid, so compilation runs."""
    if isinstance(doc, dict):
        return {k: _renumber(v, data) for k, v in doc.items()}
    if isinstance(doc, list):
        return [_renumber(v, data) for v in doc]
    if isinstance(doc, (int, float)) and not isinstance(doc, bool):
        return data.draw(numbers)
    return doc


@FUZZ
@given(data=st.data(), as_json=st.booleans())
def test_valid_structure_with_any_numbers(workdir, data, as_json):
    doc = _renumber(ANIMATION, data)
    check_all_loaders(_write(workdir, dump(doc, as_json), ".json" if as_json else ".yaml"))
