"""Lesson 04's teleoperation panel in JupyterLab, in headless Chromium (``DH2_SMOKE=1``).

The lesson runs once (the ``lesson_04`` fixture); then, in order, the
buttons, the keyboard, and a person-like key sequence that records a
successful FetchPickAndPlace demonstration and saves it. The saved file is
loaded with ``dh2_lite``'s own loader and checked against what was pressed.
"""

from __future__ import annotations

import base64
import json
import time

import numpy as np
import pytest
from lab_page import assert_no_error_output, notebook, open_notebook, run_all_cells, wait_for
from teleop_panel import TeleopPanel, pick_and_place

from dh2_lite.demos.demo_file import load_demonstrations

BUTTONS = ["+y", "+x", "up", "-y", "-x", "down", "wait", "open", "close", "finish", "discard", "save"]
SAVED = "course_outputs/my_demos.npz"  # the lesson's file, relative to the course folder


def image_bytes(panel: TeleopPanel, which: str) -> bytes:
    """The bytes of a camera image as the browser holds them (ipywidgets shows them from a blob URL)."""
    encoded = panel.root.locator(f".dh2-teleop-{which}").evaluate(
        """async image => {
            const bytes = new Uint8Array(await (await fetch(image.src)).arrayBuffer());
            let text = ''; for (const byte of bytes) text += String.fromCharCode(byte);
            return btoa(text);
        }"""
    )
    return base64.b64decode(encoded)


@pytest.fixture(scope="module")
def lesson_04(page, lab_server, screenshots) -> TeleopPanel:
    open_notebook(page, lab_server.url("lab/tree/04_demonstrations.ipynb"))
    run_all_cells(page)
    assert_no_error_output(page, "04_demonstrations")
    panel = TeleopPanel(page)
    panel.root.scroll_into_view_if_needed()
    screenshots.take(page, "lesson04_teleop_panel")
    return panel


def test_panel_renders_and_its_buttons_move_the_arm_and_save(lesson_04, course_dir, screenshots) -> None:
    panel = lesson_04
    assert panel.button_labels()[: len(BUTTONS)] == BUTTONS
    assert panel.feedback().step == 0
    overview, close_up = image_bytes(panel, "overview"), image_bytes(panel, "close-up")
    assert overview[:2] == b"\xff\xd8" and close_up[:2] == b"\xff\xd8"  # JPEG images, not blank placeholders

    panel.click("+x")
    assert panel.feedback().step == 1
    wait_for(lambda: image_bytes(panel, "overview") != overview, 10, "the overview to change after '+x'")
    assert image_bytes(panel, "close-up") != close_up
    panel.click("down")
    screenshots.take(panel.page, "lesson04_after_two_clicks")

    # The fingers: "close" takes one step with them closing, and keeps them closed.
    assert "fingers open" in panel.status()
    before_closing = image_bytes(panel, "close-up")
    panel.click("close")
    wait_for(lambda: image_bytes(panel, "close-up") != before_closing, 10, "the close-up to show the fingers")
    assert "fingers closed" in panel.status()

    panel.click("finish", changed=lambda: "kept the episode" in panel.message())
    panel.click("save", changed=lambda: "saved:" in panel.message())
    assert "now holds 1 episode(s)" in panel.message()
    screenshots.take(panel.page, "lesson04_saved")
    demos = load_demonstrations(course_dir / SAVED, env_id="FetchPickAndPlace-v4")
    assert demos.num_episodes == 1 and demos.source.tolist() == ["human"]
    assert demos.action.shape == (1, 50, 4)
    # The step size is 0.5 and the fingers start open (1): +x, down, then a step closing them.
    assert np.allclose(demos.action[0, :3], [[0.5, 0, 0, 1], [0, 0, -0.5, 1], [0, 0, 0, -1]])
    assert np.all(demos.action[0, 3:] == 0)  # padded with "hold"


def _settled_step(panel, within_s: float = 3.0) -> int:
    """The panel's step count once two readings 0.3 s apart agree: a busy kernel may still be working
    through the steps queued before the key came up (seen: two more, 0.3 s after the key-up)."""
    deadline = time.monotonic() + within_s
    step = panel.feedback().step
    while time.monotonic() < deadline:
        time.sleep(0.3)
        now = panel.feedback().step
        if now == step:
            return step
        step = now
    raise AssertionError(f"the arm kept moving for {within_s} s after the key came up (step {step})")


def test_holding_a_key_moves_the_arm_at_the_control_rate(lesson_04, screenshots) -> None:
    panel = lesson_04
    page = panel.page
    panel.click("discard", changed=lambda: "discarded" in panel.message())
    cells_before = notebook(page).locator(".jp-Cell").count()
    panel.point_at_cameras()
    before = image_bytes(panel, "close-up")
    started = time.monotonic()
    page.keyboard.down("ArrowRight")
    time.sleep(1.0)
    page.keyboard.up("ArrowRight")
    held_s = time.monotonic() - started
    steps = _settled_step(panel)
    rate = steps / held_s
    print(f"holding ArrowRight for {held_s:.2f} s took {steps} steps ({rate:.1f} steps/s; the rate is 25)")
    # At most 25 steps/s over the time the key was held (1 s, longer when a busy machine is slow to
    # deliver the key-up), plus the step of the keydown itself; a busy 2-core machine may be slower.
    assert 8 <= steps <= 25 * held_s + 3, (steps, held_s)
    time.sleep(0.5)
    assert panel.feedback().step == steps, "the arm kept moving after the key came up"
    assert image_bytes(panel, "close-up") != before
    # A tap is one step, and the letter keys reach the panel, not JupyterLab's shortcuts
    # (in command mode c copies a cell, o hides outputs, s would be the "down" key here).
    for key in ("w", "s", "o", "c", " "):
        panel.tap(key)
    assert panel.feedback().step == steps + 5
    assert notebook(page).locator(".jp-Cell").count() == cells_before
    assert panel.root.locator(".dh2-teleop-overview").is_visible()
    screenshots.take(page, "lesson04_keyboard")
    panel.click("discard", changed=lambda: "discarded" in panel.message())


def test_a_person_like_key_sequence_records_a_pick_and_place(lesson_04, course_dir, screenshots) -> None:
    """The keys a person would press, with a reaction time between moves; timed and saved."""
    panel = lesson_04
    panel.click("discard")  # a fresh episode, whatever the test before this one left behind
    assert panel.feedback().step == 0
    saved = course_dir / SAVED
    saved_before = load_demonstrations(saved).num_episodes if saved.exists() else 0
    started = time.monotonic()
    final = pick_and_place(panel)
    screenshots.take(panel.page, "lesson04_pick_and_place_at_goal")
    panel.click("finish", changed=lambda: "kept the episode" in panel.message())
    panel.click("save", changed=lambda: "saved:" in panel.message())
    elapsed = time.monotonic() - started
    demos = load_demonstrations(course_dir / SAVED, env_id="FetchPickAndPlace-v4")
    timing = {
        "seconds": round(elapsed, 1),
        "success": bool(demos.success[-1]),
        "steps": final.step,
        "final_distance_to_goal_cm": final.distance_to_goal_cm,
        "seed": int(demos.seed[-1]),
    }
    (screenshots.folder / "pick_and_place_timing.json").write_text(json.dumps(timing, indent=1))
    print(f"person-like FetchPickAndPlace demonstration by keyboard: {timing}")
    assert final.is_success and demos.success[-1], f"the scripted demonstration failed: {timing}"
    assert demos.num_episodes == saved_before + 1
