"""Lesson 04's teleop panel, seen from the browser: read its feedback, click its buttons, hold its keys.

``TeleopPanel`` reads only what a person sees: the camera images (their
bytes, to tell that they changed), the feedback line under them (parsed by
``parse_feedback``), and the panel's message line, where ``dh2_lite.demos.teleop``
reports a failing control by name. Every click and key is followed by a
check of that line, so a broken button fails the test with its name.

``pick_and_place`` is a person-like key sequence: look at the feedback, tap
a key (with Shift for the long moves), pause for a reaction time, again.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass

from lab_page import wait_for
from playwright.sync_api import Page

REACTION_S = 0.25
"""A person's pause between seeing the arm arrive and the next key."""


_NUMBERS = r"x ([+-]\d+\.\d) y ([+-]\d+\.\d) z ([+-]\d+\.\d) cm"


@dataclass(frozen=True)
class PanelFeedback:
    """The panel's feedback line as numbers (centimetres)."""

    step: int
    horizon: int
    is_success: bool
    distance_to_goal_cm: float
    to_goal_cm: tuple[float, float, float]
    block_from_gripper_cm: tuple[float, float, float] | None


def parse_feedback(text: str) -> PanelFeedback:
    """Read ``dh2_lite.demos.teleop.describe``'s line back into numbers; fail if it is not there."""
    step = re.search(r"step (\d+)/(\d+)", text)
    distance = re.search(r"distance to goal (\d+\.\d) cm", text)
    to_goal = re.search(r"goal from (?:block|gripper): " + _NUMBERS, text)
    assert step and distance and to_goal, f"the panel's feedback line is not what dh2_lite shows: {text!r}"
    block = re.search(r"block from gripper: " + _NUMBERS, text)
    return PanelFeedback(
        step=int(step.group(1)),
        horizon=int(step.group(2)),
        is_success="GOAL REACHED" in text,
        distance_to_goal_cm=float(distance.group(1)),
        to_goal_cm=tuple(float(value) for value in to_goal.groups()),
        block_from_gripper_cm=tuple(float(value) for value in block.groups()) if block else None,
    )


class TeleopPanel:
    """The one ``.dh2-teleop`` panel on the page."""

    def __init__(self, page: Page) -> None:
        self.page = page
        self.root = page.locator(".dh2-teleop")
        self.root.wait_for(timeout=60_000)

    # --- what a person sees -------------------------------------------------------
    def feedback(self) -> PanelFeedback:
        return parse_feedback(self.root.locator(".dh2-teleop-status").inner_text())

    def message(self) -> str:
        return self.root.locator(".dh2-teleop-message").inner_text()

    def status(self) -> str:
        """The whole status text: the feedback line, the episode's seed, the fingers."""
        return self.root.locator(".dh2-teleop-status").inner_text()

    def image_bytes(self, which: str = "overview") -> str:
        """The ``src`` of a camera image (a data URL, or a blob URL that changes with the bytes)."""
        return self.root.locator(f".dh2-teleop-{which}").get_attribute("src") or ""

    def button(self, label: str):
        return self.root.get_by_role("button", name=label, exact=True)

    def button_labels(self) -> list[str]:
        return [text.strip() for text in self.root.locator("button").all_inner_texts()]

    # --- what a person does -------------------------------------------------------
    def assert_no_failure(self, control: str) -> None:
        message = self.message()
        assert "failed" not in message, f"the '{control}' control failed in the browser: {message}"

    def click(self, label: str, changed=None, timeout_s: float = 30) -> None:
        """Click a button and wait until ``changed()`` (default: the message or feedback line changes)."""
        before = (self.message(), self.root.locator(".dh2-teleop-status").inner_text())
        self.button(label).click()

        def done() -> bool:
            if "failed" in self.message():
                return True
            if changed is not None:
                return changed()
            return (self.message(), self.root.locator(".dh2-teleop-status").inner_text()) != before

        wait_for(done, timeout_s, f"the panel to respond to the '{label}' button")
        self.assert_no_failure(label)

    def point_at_cameras(self) -> None:
        """Keys reach the panel while the pointer is over the cameras (ipyevents listens there)."""
        self.root.locator(".dh2-teleop-cameras").hover()

    def tap(self, key: str, timeout_s: float = 10) -> None:
        """Press and release ``key``; wait until it took its one step."""
        step = self.feedback().step
        self.page.keyboard.press(key)
        wait_for(
            lambda: self.feedback().step > step or "failed" in self.message(),
            timeout_s,
            f"a step after tapping {key!r}; the panel shows: {self.root.inner_text()[:600]!r}",
        )
        self.assert_no_failure(f"key {key}")

    def hold(self, key: str, until, max_s: float = 5.0, fast: bool = False) -> int:
        """Hold ``key`` (with Shift if ``fast``) until ``until(feedback)`` or ``max_s``; return the steps."""
        start = self.feedback().step
        if fast:
            self.page.keyboard.down("Shift")
        self.page.keyboard.down(key)
        try:
            deadline = time.monotonic() + max_s
            while time.monotonic() < deadline:
                feedback = self.feedback()
                if until(feedback) or feedback.step >= feedback.horizon or "failed" in self.message():
                    break
                time.sleep(0.01)
        finally:
            self.page.keyboard.up(key)
            if fast:
                self.page.keyboard.up("Shift")
        time.sleep(0.1)  # the step in flight when the key came up
        self.assert_no_failure(f"key {key}")
        return self.feedback().step - start


# --- the person-like demonstration -----------------------------------------------------
# Keys in the close-up's frame (dh2_lite.demos.teleop_keys): arrows move in x/y, w/s in z.
_AXIS_KEYS = {0: ("ArrowDown", "ArrowUp"), 1: ("ArrowRight", "ArrowLeft"), 2: ("w", "s")}


def _move_along(panel: TeleopPanel, axis: int, offset, close_cm: float, fast_beyond_cm: float = 4.0) -> None:
    """Bring ``offset(feedback)[axis]`` (cm, target minus gripper) within ``close_cm`` by key taps.

    Beyond ``fast_beyond_cm`` each tap is Shift+key (a 5 cm step), then plain
    taps (2.5 cm). Taps, not a held key: the panel's picture lags the arm by a
    few steps while a key is held (see the report of issue 12), so a person
    lining up a grasp taps and looks.
    """
    plus, minus = _AXIS_KEYS[axis]
    for _ in range(12):
        value = offset(panel.feedback())[axis]
        if abs(value) <= close_cm:
            return
        key = plus if value > 0 else minus
        panel.tap(f"Shift+{key}" if abs(value) > fast_beyond_cm else key)
        time.sleep(REACTION_S)


def pick_and_place(panel: TeleopPanel) -> PanelFeedback:
    """Grasp the block, carry it to the goal and hold it there to step T; return the last feedback.

    Uses only the panel's feedback line (the offsets a person judges from the
    cameras) and the keys. The step size stays at the panel's default (half
    of 5 cm per step; with Shift, for the long moves, all of it).
    """

    def to_block(feedback: PanelFeedback):
        return feedback.block_from_gripper_cm

    def to_goal(feedback: PanelFeedback):
        return feedback.to_goal_cm

    panel.point_at_cameras()
    panel.tap("o")  # open the fingers
    # Above the block, fingers open.
    _move_along(panel, 1, to_block, close_cm=1.25)
    _move_along(panel, 0, to_block, close_cm=1.25)

    # Down around it, then close the fingers and squeeze for a moment.
    def to_grasp_height(feedback: PanelFeedback):  # the fingers' middle half a centimetre above the block's
        return (0.0, 0.0, to_block(feedback)[2] + 0.5)

    _move_along(panel, 2, to_grasp_height, close_cm=1.25)
    for _ in range(3):  # close the fingers: three steps squeezing
        panel.tap("c")
    time.sleep(REACTION_S)
    # Lift it clear of the table, go to the goal's height, over the goal, and check the height again
    # (the fingers keep squeezing: "c" is kept until "o").
    panel.tap("w")
    panel.tap("w")
    for axis in (2, 1, 0, 2):
        _move_along(panel, axis, to_goal, close_cm=1.5)
    # Wait there until the episode's last step.
    panel.hold(" ", until=lambda feedback: feedback.step >= feedback.horizon, max_s=10)
    return panel.feedback()
