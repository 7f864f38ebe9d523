"""The studio in a real browser: Debian's Chromium, driven by Playwright (its own browser download is never used).

The page loads without console errors and asks nothing of any address but the studio's own; dragging a key and
pressing Ctrl+S changes exactly that value in the file; dragging a key past a limit marks the violation;
scrubbing changes the robot view; an edit on disk shows up in the page, and one that meets unsaved edits is
shown as a conflict that keeps both. One browser for the module; a fresh studio and page per test.

``SERVOTWEEN_SCREENSHOT=1`` also writes the page's screenshot to docs/studio.png (the one docs/studio.md shows).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from _studio import copy_of_demo, studio_on

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = Path("/usr/bin/chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-dev-shm-usage"]

playwright_api = pytest.importorskip("playwright.sync_api")


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing on CI: .ci/run installs it (apt-get install -y chromium)")
        pytest.skip(f"no Chromium at {CHROMIUM} (apt-get install chromium) to run the studio's browser tests")
    with playwright_api.sync_playwright() as p:          # a fresh profile of its own (Playwright's temporary one)
        b = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=FLAGS)
        yield b
        b.close()


@pytest.fixture
def studio(tmp_path, monkeypatch):
    path = copy_of_demo(tmp_path)
    monkeypatch.chdir(tmp_path)                 # opened as `servotween studio demo.yaml` would open it
    with studio_on(Path(path.name)) as served:
        yield served, path


@pytest.fixture
def page(browser, studio):
    served, _ = studio
    # the test's own probes are evaluated by Playwright: the page's policy (no eval) is for pages, not for them
    context = browser.new_context(viewport={"width": 1500, "height": 1000}, bypass_csp=True)
    page = context.new_page()
    page.problems = []
    page.requests = []
    page.on("console", lambda m: page.problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: page.problems.append(f"page error: {e}"))
    page.on("request", lambda r: page.requests.append(r.url))
    page.on("websocket", lambda ws: page.requests.append(ws.url))
    page.goto(served.url)
    page.wait_for_selector("[data-graph] [data-joint=base][data-key='1']")
    page.wait_for_function("document.querySelector('[data-view=robot]').dataset.frames >= 1")
    yield page
    context.close()


def drawn(page) -> int:
    """How many times the page has drawn the scene."""
    return int(page.get_attribute("body", "data-drawn") or 0)


def wait_redrawn(page, since: int) -> None:
    page.wait_for_function(f"Number(document.body.dataset.drawn) > {since}")


def answered(page) -> int:
    """The id of the last edit whose model the page has drawn."""
    return int(page.get_attribute("body", "data-latency-id") or 0)


def wait_answered(page, since: int) -> None:
    page.wait_for_function(f"Number(document.body.dataset.latencyId || 0) > {since}")


def eventually(condition, timeout: float = 10.0) -> None:
    import time

    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.02)


def drag(page, selector: str, dx: float, dy: float) -> None:
    box = page.locator(selector).bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + dx / 2, y + dy / 2, steps=4)
    page.mouse.move(x + dx, y + dy, steps=4)
    page.mouse.up()


def test_the_page_loads_with_no_console_errors_and_no_request_elsewhere(page, studio):
    served, _ = studio
    origin = served.url.split("/?")[0]
    page.wait_for_timeout(300)
    assert page.problems == []
    assert page.requests, "the page made no request?"
    outside = [u for u in page.requests if not re.match(rf"(http|ws)://127\.0\.0\.1:{served.studio.port}/", u)
               and not u.startswith(("data:", "blob:"))]
    assert outside == [], outside
    assert page.requests[0].startswith(origin)
    keys = page.locator("[data-graph] [data-key]").count()
    assert keys == sum(len(k.pose) for k in served.studio.editor.anim.keyframes)
    assert page.get_attribute("#playhead", "data-time") == "0"
    assert page.locator("[data-timeline]").count() == 1
    shot = ROOT / "docs" / "studio.png" if os.environ.get("SERVOTWEEN_SCREENSHOT") else None
    if shot is not None:                    # the gripper's key past its limit, its side panel open
        page.locator("[data-graph] [data-joint=gripper][data-key='3']").click()
        since = answered(page)
        page.fill("[data-field=value]", "70")
        page.press("[data-field=value]", "Enter")
        wait_answered(page, since)
        page.mouse.click(*_ruler_point(page, 0.42))
        page.wait_for_timeout(500)
        page.screenshot(path=str(shot))


def _ruler_point(page, share: float) -> tuple[float, float]:
    box = page.locator("[data-timeline]").bounding_box()
    return box["x"] + box["width"] * share, box["y"] + box["height"] / 2


def test_dragging_a_key_and_ctrl_s_changes_exactly_that_value_in_the_file(page, studio):
    served, path = studio
    before = path.read_text()
    key = "[data-graph] [data-joint=base][data-key='1']"
    since = answered(page)
    drag(page, key, 2, 40)                          # down: the value only (the dominant axis)
    wait_answered(page, since)
    page.wait_for_function("document.getElementById('dirty').textContent !== ''")
    value = served.studio.editor.anim.keyframes[1].pose["base"]
    assert value < 40
    page.keyboard.press("Control+s")
    page.wait_for_function("document.getElementById('message').textContent.startsWith('saved')")
    after = path.read_text()
    changed = [(a, b) for a, b in zip(before.splitlines(), after.splitlines()) if a != b]
    assert changed == [("    pose: {base: 40, shoulder: 30, elbow: -60, wrist_pitch: 30}",
                        f"    pose: {{base: {value:g}, shoulder: 30, elbow: -60, wrist_pitch: 30}}")]
    assert len(before.splitlines()) == len(after.splitlines())
    assert page.locator("#dirty").text_content() == ""


def test_dragging_a_key_past_a_limit_marks_the_violation(page, studio):
    assert page.locator("[data-violation=gripper]").count() == 0
    since = answered(page)
    drag(page, "[data-graph] [data-joint=gripper][data-key='3']", 0, -150)     # up, past max 55 deg
    wait_answered(page, since)
    page.wait_for_selector("[data-violation=gripper]")
    title = page.locator("[data-violation=gripper] title").first.text_content()
    assert re.search(r"^demo\.yaml:\d+: joint 'gripper': position reaches [\d.]+ deg at t = .*beyond max 55 deg", title)
    assert page.locator("#violations li").count() >= 1


def test_scrubbing_changes_the_robot_view(page, studio):
    view = page.locator("[data-view=robot]")
    page.wait_for_function("document.querySelector('[data-view=robot]').dataset.shown === '0'")
    first = view.screenshot()
    ruler = page.locator("[data-timeline]").bounding_box()
    page.mouse.click(ruler["x"] + ruler["width"] * 0.22, ruler["y"] + ruler["height"] / 2)
    t = float(page.get_attribute("#playhead", "data-time"))
    assert 1.0 < t < 2.5
    page.wait_for_function(f"document.querySelector('[data-view=robot]').dataset.shown === '{t}'")
    page.wait_for_timeout(100)
    assert view.screenshot() != first


def test_an_edit_on_disk_shows_up_in_the_page(page, studio):
    served, path = studio
    cy = page.get_attribute("[data-graph] [data-joint=base][data-key='1']", "cy")
    since = drawn(page)
    path.write_text(path.read_text().replace("{base: 40,", "{base: -20,"))
    wait_redrawn(page, since)
    assert page.get_attribute("[data-graph] [data-joint=base][data-key='1']", "cy") != cy
    assert "reloaded" in page.locator("#message").text_content()
    assert served.studio.editor.anim.keyframes[1].pose["base"] == -20


def test_a_disk_edit_meeting_unsaved_edits_is_a_conflict_that_keeps_both(page, studio):
    served, path = studio
    since = answered(page)
    drag(page, "[data-graph] [data-joint=base][data-key='1']", 0, 30)
    wait_answered(page, since)
    mine = served.studio.editor.anim.keyframes[1].pose["base"]
    assert mine < 40
    path.write_text(path.read_text().replace("{base: 40,", "{base: -20,"))
    page.wait_for_selector("#conflict:not([hidden])")
    assert served.studio.editor.anim.keyframes[1].pose["base"] == mine      # nothing dropped
    page.click("#take-disk")
    eventually(lambda: served.studio.editor.anim.keyframes[1].pose["base"] == -20)
    page.wait_for_selector("#conflict", state="hidden")
    page.keyboard.press("Control+z")                                       # mine is one undo away
    eventually(lambda: served.studio.editor.anim.keyframes[1].pose["base"] == mine)


def test_keys_can_be_added_selected_together_and_deleted(page, studio):
    served, _ = studio
    lane = page.locator("[data-graph] [data-lane=elbow]").bounding_box()
    ruler = page.locator("[data-timeline]").bounding_box()
    since = answered(page)
    page.mouse.dblclick(ruler["x"] + ruler["width"] * 0.35, lane["y"] + lane["height"] * 0.3)
    wait_answered(page, since)
    anim = served.studio.editor.anim
    added = [i for i, k in enumerate(anim.keyframes) if "elbow" in k.pose and 2.0 < k.t < 3.5]
    assert len(added) == 1
    index = added[0]
    key = f"[data-graph] [data-joint=elbow][data-key='{index}']"
    page.click(key)
    page.click("[data-graph] [data-joint=elbow][data-key='0']", modifiers=["Shift"])
    assert page.locator("[data-graph] .key.selected").count() == 2
    since = answered(page)
    page.keyboard.press("Delete")
    wait_answered(page, since)
    poses = [k.pose for k in served.studio.editor.anim.keyframes]
    assert not any("elbow" in p for p in poses[:1]) and sum("elbow" in p for p in poses) == 3
    page.keyboard.press("Control+z")
    eventually(lambda: sum("elbow" in k.pose for k in served.studio.editor.anim.keyframes) == 5)


def test_the_side_panel_sets_a_keys_ease(page, studio):
    served, path = studio
    page.click("[data-graph] [data-joint=gripper][data-key='3']")
    since = answered(page)
    page.select_option("[data-field=ease]", "in_out")
    wait_answered(page, since)
    assert served.studio.editor.anim.keyframes[3].ease["gripper"].type == "in_out"
    assert "    ease: {gripper: in_out}" in served.studio.editor.text



def test_the_side_panel_sets_a_methods_options(page, studio):
    served, path = studio
    page.click("[data-graph] [data-joint=elbow][data-key='1']")
    since = answered(page)
    page.select_option("[data-field=method]", "kochanek_bartels")
    wait_answered(page, since)
    assert served.studio.editor.anim.keyframes[1].interpolation["elbow"].name == "kochanek_bartels"
    since = answered(page)
    page.fill("[data-field=method-tension]", "0.5")
    page.press("[data-field=method-tension]", "Enter")
    wait_answered(page, since)
    spec = served.studio.editor.anim.keyframes[1].interpolation["elbow"]
    assert (spec.name, dict(spec.options)) == ("kochanek_bartels", {"tension": 0.5, "continuity": 0.0, "bias": 0.0})
    assert "{method: kochanek_bartels, tension: 0.5}" in served.studio.editor.text
    page.fill("[data-field=method-bias]", "5")               # outside [-1, 1]: refused with the loader's message
    page.press("[data-field=method-bias]", "Enter")
    page.wait_for_selector("#message.error")
    assert "bias" in page.inner_text("#message")
    assert "tension: 0.5}" in served.studio.editor.text and "bias" not in served.studio.editor.text
