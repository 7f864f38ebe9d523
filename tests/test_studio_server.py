"""The studio's server: served on 127.0.0.1, every request needs the token (403 without), a socket from another
origin (or another Host) is refused, edits come back as the scene the page draws, save writes exactly the edit,
a bundled example is saved as a new file, and live mode refuses what exceeds the robot's limits."""

from __future__ import annotations

import asyncio
import urllib.error
import urllib.request

import aiohttp
import pytest

from servotween.controller.document.animation import load_animation
from servotween.controller.studio.server import Options

from _studio import DEMO, copy_of_demo, socket_url, studio_on, talk


@pytest.fixture
def served(tmp_path):
    with studio_on(copy_of_demo(tmp_path)) as s:
        yield s


def status(url: str, headers: dict[str, str] | None = None) -> int:
    try:
        with urllib.request.urlopen(urllib.request.Request(url, headers=headers or {}), timeout=10) as r:
            return r.status
    except urllib.error.HTTPError as e:
        return e.code
    except urllib.error.URLError:
        return 0                                # nothing listens there


def test_served_on_127_0_0_1_with_a_token_in_the_url(served):
    assert served.url.startswith(f"http://127.0.0.1:{served.studio.port}/?token=")
    assert len(served.studio.token) >= 32
    assert served.studio.address[0] == "127.0.0.1"


def test_every_request_needs_the_token(served):
    base = served.url.split("/?")[0]
    token = served.studio.token
    assert status(served.url) == 200
    for path in ("/", "/static/studio.js", "/api/scene", "/api/frame?time=1", "/ws"):
        assert status(base + path) == 403, path
        assert status(base + path + ("&" if "?" in path else "?") + "token=wrong") == 403, path
    assert status(f"{base}/static/studio.js?token={token}") == 200
    assert status(f"{base}/api/scene?token={token}") == 200


def test_a_request_naming_another_host_is_refused(served):
    assert status(served.url, {"Host": f"evil.example:{served.studio.port}"}) == 403


def test_a_socket_from_another_origin_is_refused(served):
    async def attempt(origin: str | None) -> int:
        async with aiohttp.ClientSession() as http:
            headers = {"Origin": origin} if origin else {}
            try:
                async with http.ws_connect(socket_url(served), headers=headers):
                    return 101
            except aiohttp.WSServerHandshakeError as e:
                return e.status

    assert asyncio.run(attempt("http://evil.example")) == 403
    assert asyncio.run(attempt(f"http://127.0.0.1:{served.studio.port + 1}")) == 403
    assert asyncio.run(attempt(None)) == 403
    assert asyncio.run(attempt(served.url.split("/?")[0])) == 101


def test_an_edit_comes_back_as_the_scene_and_save_writes_exactly_it(served, tmp_path):
    path = tmp_path / "demo.yaml"
    before = path.read_text()
    got = asyncio.run(talk(served, [{"type": "edit", "id": 7, "edits": [
        {"op": "value", "index": 1, "joint": "base", "value": 25.5}]}], until="model"))
    model = got[-1]
    assert model["id"] == 7 and model["state"]["dirty"]
    assert model["scene"]["keys"][1]["pose"]["base"] == 25.5
    curve = model["scene"]["curves"]
    i = curve["t"].index(1.5)
    assert curve["played"]["base"]["p"][i] == pytest.approx(25.5)      # sampled from the compiled motion
    got = asyncio.run(talk(served, [{"type": "save"}], until="notice"))
    assert got[-1]["notice"] == f"saved {path}"
    after = path.read_text()
    changed = [(a, b) for a, b in zip(before.splitlines(), after.splitlines()) if a != b]
    assert changed == [("    pose: {base: 40, shoulder: 30, elbow: -60, wrist_pitch: 30}",
                        "    pose: {base: 25.5, shoulder: 30, elbow: -60, wrist_pitch: 30}")]
    assert load_animation(path).keyframes[1].pose["base"] == 25.5


def test_a_bad_edit_is_one_line_and_changes_nothing(served):
    got = asyncio.run(talk(served, [{"type": "edit", "id": 1, "edits": [
        {"op": "time", "index": 2, "time": 1.0}]}], until="error"))
    assert got[-1]["id"] == 1
    assert "demo.yaml:" in got[-1]["error"] and "not after the previous key's" in got[-1]["error"]
    assert "\n" not in got[-1]["error"] and not served.studio.editor.dirty


def test_undo_and_redo_step_through_the_edits(served):
    edit = {"type": "edit", "id": 1, "edits": [{"op": "value", "index": 1, "joint": "base", "value": 10}]}
    asyncio.run(talk(served, [edit], until="model"))
    asyncio.run(talk(served, [{"type": "undo"}], until="model"))
    text = served.studio.editor.text
    assert "{base: 40," in text and served.studio.editor.can_redo
    asyncio.run(talk(served, [{"type": "redo"}], until="model"))
    assert "{base: 10," in served.studio.editor.text


def test_a_bundled_example_is_saved_as_a_new_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with studio_on(DEMO) as served:
        asyncio.run(talk(served, [{"type": "edit", "id": 1, "edits": [
            {"op": "value", "index": 1, "joint": "base", "value": 30}]}], until="model"))
        got = asyncio.run(talk(served, [{"type": "save"}], until="error"))
        assert "read-only template" in got[-1]["error"]
        (tmp_path / "taken.yaml").write_text("keep me")
        got = asyncio.run(talk(served, [{"type": "save", "as": "taken.yaml"}], until="error"))
        assert "exists" in got[-1]["error"] and (tmp_path / "taken.yaml").read_text() == "keep me"
        got = asyncio.run(talk(served, [{"type": "save", "as": "mine.yaml"}], until="notice"))
        assert got[-1]["notice"] == "saved mine.yaml"
        assert load_animation(tmp_path / "mine.yaml").keyframes[1].pose["base"] == 30
        assert served.studio.editor.path.name == "mine.yaml" and not served.studio.editor.template
    assert "base: 40" in DEMO.read_text()


def test_the_robot_view_is_a_jpeg_of_the_pose_at_a_time(served):
    token = served.studio.token
    base = served.url.split("/?")[0]
    frames = []
    for t in (0, 1.5):
        with urllib.request.urlopen(f"{base}/api/frame?time={t}&token={token}", timeout=20) as r:
            assert r.headers["Content-Type"] == "image/jpeg"
            frames.append(r.read())
    assert frames[0][:2] == b"\xff\xd8" and frames[0] != frames[1]


def test_live_refuses_an_animation_beyond_the_limits_and_nothing_moves(tmp_path):
    path = copy_of_demo(tmp_path)
    with studio_on(path, fast=False) as served:
        got = asyncio.run(talk(served, [{"type": "edit", "id": 1, "edits": [
            {"op": "value", "index": 1, "joint": "base", "value": 160}]}], until="model"))
        assert any(v["joint"] == "base" for v in got[-1]["scene"]["violations"])
        got = asyncio.run(talk(served, [{"type": "live", "on": True, "time": 0}],
                               until=lambda m: m["type"] == "live" and m["message"]))
        live = got[-1]
        assert live["on"] is False and "not played" in live["message"], live
        session = served.studio.live.session
        assert session is not None
        assert abs(session.state().position[0]) < 1e-3           # the base never left its start pose


def test_host_option_serves_there(tmp_path):
    with studio_on(copy_of_demo(tmp_path), options=Options(host="127.0.0.2")) as served:
        assert served.url.startswith("http://127.0.0.2:")
        assert status(served.url) == 200
        assert status(served.url.replace("127.0.0.2", "127.0.0.1")) == 0


@pytest.mark.parametrize("edits, expected", [
    ("not a list", "expected a list of edits"),
    ([{"op": "explode"}], "expected an edit with op one of"),
    ([{"op": "value", "index": "1", "joint": "base", "value": 1}], "expected a keyframe index from 0 to 7"),
    ([{"op": "delete", "index": 99, "joint": "base"}], "expected a keyframe index"),
    ([{"op": "value", "index": 1, "joint": "gripper", "value": 1}], "expected a joint the keyframe poses"),
    ([{"op": "value", "index": 1, "joint": "base", "value": "high"}], "expected a number for value"),
    ([{"op": "anticipate", "index": 1, "anticipate": {"amount": "x", "time": 1}}], "expected a number for amount"),
    ([{"op": "tangent", "index": 1, "joint": "base", "tangent": [1, "a"]}], "expected a number for tangent"),
    ([{"op": "ease", "index": 1, "joint": "base", "ease": ["in"]}], "ease: expected a name, a mapping or null"),
    ([{"op": "ease", "index": 1, "joint": "base", "ease": "sideways"}], "demo.yaml:"),
])
def test_a_malformed_edit_is_a_one_line_error(served, edits, expected):
    got = asyncio.run(talk(served, [{"type": "edit", "id": 3, "edits": edits}], until="error"))
    assert expected in got[-1]["error"] and "\n" not in got[-1]["error"]
    assert not served.studio.editor.dirty


def test_the_re_check_after_each_edit_finds_what_a_fresh_check_finds(tmp_path):
    """The studio's twin remembers efforts between edits: its violations after a run of edits (torque ones
    included) are those of `check` on the same text with a twin of its own."""
    from servotween.controller.document.animation import parse_animation_text
    from servotween.controller.session.backends import make_twin
    from servotween.controller.session.session import load_robot
    from servotween.controller.studio.scene import check

    path = tmp_path / "heavy.yaml"
    path.write_text("name: heavy\nunits: deg\nkeyframes:\n  - t: 0\n    pose: {shoulder: 0, elbow: 0}\n"
                    "  - t: 0.3\n    pose: {shoulder: 60, elbow: -60}\n  - t: 0.6\n    pose: {shoulder: 0, elbow: 0}\n"
                    "  - t: 1.5\n    pose: {shoulder: 30, elbow: 10}\n")
    with studio_on(path) as s:
        editor = s.studio.editor
        for k, value in enumerate((80.0, 85.0, 20.0, 90.0)):
            editor.apply([{"op": "value", "index": 1 + k % 2, "joint": "shoulder", "value": value}])
        config = load_robot("arm")
        fresh = check(parse_animation_text(editor.text, path), config, make_twin(config)).report
        got = editor.loaded.report
        assert s.studio.twin is not None and 0 < s.studio.twin.remember().computed
        assert [(v.joint, v.kind, v.time, v.value) for v in got.violations] == \
            [(v.joint, v.kind, v.time, v.value) for v in fresh.violations]
        assert any(v.kind == "torque" for v in fresh.violations)
