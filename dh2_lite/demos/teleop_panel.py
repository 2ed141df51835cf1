"""The teleoperation panel: ``TeleopRecorder`` (``demos.teleop``) in a notebook widget.

Two live cameras (the overview, and a close-up that follows the gripper, for
judging the fingers against the block), the feedback a person needs (step
count, distance to the goal, success), buttons, and keyboard control
(``dh2_lite.demos.teleop_keys``: hold a key and the arm moves at the control
rate). Lesson 04 shows it; ``tests/browser`` drives it in JupyterLab.
"""

from __future__ import annotations

import io

import numpy as np

from dh2_lite.demos.teleop import TeleopRecorder, describe
from dh2_lite.errors import UserError


def encode_jpeg(frame: np.ndarray, quality: int = 90) -> bytes:
    """JPEG bytes of an ``(H, W, 3)`` uint8 image: what the live panel sends.

    About 10x faster to encode than PNG (0.4 ms against 5 ms at 320x320), which
    matters when two cameras update 25 times a second.
    """
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(frame).save(buffer, format="JPEG", quality=quality)
    return buffer.getvalue()


KEY_HELP = (
    "Keyboard: point at the cameras, then hold <b>←/→</b> (left/right), <b>↑/↓</b> (away/towards you), "
    "<b>w/s</b> (up/down), <b>o/c</b> (open/close the fingers), <b>space</b> (wait); with <b>Shift</b>, "
    "steps twice as long. A tap is one step; holding moves the arm at the control rate."
)


def teleop_widget(recorder: TeleopRecorder, path: str = "my_demos.npz"):
    """A notebook panel that drives ``recorder``: two cameras, feedback, keyboard, buttons.

    Each motion button (and each key, ``dh2_lite.demos.teleop_keys``) takes one step
    moving the gripper by ``size`` (the slider, as a fraction of 5 cm) along
    that axis; holding a key keeps stepping at the control rate. "wait" takes
    a step without moving. "open" and "close" (and the o/c keys) set the fingers
    (1 open, -1 closed) for every step from then on and take one step. Buttons, not
    a slider: a click is one message, sent in order with the motion clicks, while a
    slider's last value can be held back while the kernel is busy and arrive after
    the click that should have used it (jupyter-widgets/ipywidgets#1382). "finish" keeps the episode
    (padded to T steps), "discard" drops it, "save" appends the kept episodes
    to the file named in the box.

    A failure in any control is shown in the panel, naming the control
    (``'save' failed: ...``), and raised again so the kernel logs the traceback.
    """
    import ipywidgets as widgets

    from dh2_lite.demos.teleop_keys import FAST_KEY, FINGER_KEYS, ControlLoop, HeldKeys, motion_of, step_scale

    width, height = recorder.image_size
    overview = widgets.Image(format="jpeg", width=width, height=height, layout=widgets.Layout(margin="2px"))
    close_up = widgets.Image(format="jpeg", width=width, height=height, layout=widgets.Layout(margin="2px"))
    overview.add_class("dh2-teleop-overview")
    close_up.add_class("dh2-teleop-close-up")
    cameras = widgets.HBox([overview, close_up])
    cameras.add_class("dh2-teleop-cameras")
    status = widgets.HTML()
    status.add_class("dh2-teleop-status")
    message = widgets.HTML()
    message.add_class("dh2-teleop-message")
    size = widgets.FloatSlider(value=0.5, min=0.1, max=1.0, step=0.1, description="step size")
    fingers = {"command": 1.0}  # open; what every step sends, until "close" (or c) changes it
    file_box = widgets.Text(value=str(path), description="file")

    def refresh(note: str = "") -> None:
        overview.value = encode_jpeg(recorder.frame())
        close_up.value = encode_jpeg(recorder.close_up_frame())
        text = describe(recorder.feedback())
        colour = "green" if recorder.is_success else "black"
        status.value = (
            f"<span style='color:{colour}'>{text}</span><br>episode seed {recorder.seed} &middot; "
            f"kept {len(recorder.finished)} unsaved episode(s) &middot; "
            f"fingers {'open' if fingers['command'] > 0 else 'closed'}"
        )
        message.value = note

    def guarded(label: str, handler):
        """``handler`` with its failures shown in the panel under ``label``, then raised again."""

        def run(*arguments):
            try:
                return handler(*arguments)
            except UserError as error:
                message.value = f"<span style='color:red'>{error}</span>"
            except Exception as error:
                failure = f"'{label}' failed: {type(error).__name__}: {error}"
                message.value = f"<span style='color:red'>{failure}</span>"
                raise

        return run

    def take_step(dx: float, dy: float, dz: float, scale: float | None = None) -> bool:
        """One step of ``scale`` (default ``size``) along ``(dx, dy, dz)``; False once the episode is full."""
        if recorder.steps >= recorder.horizon:
            refresh(f"all {recorder.horizon} steps taken: press 'finish' to keep the episode or 'discard'")
            return False
        s = size.value if scale is None else scale
        recorder.step(dx * s, dy * s, dz * s, fingers["command"])
        refresh()
        return True

    def mover(dx: float, dy: float, dz: float):
        return lambda _button: take_step(dx, dy, dz)

    def fingers_to(command: float):
        def set_and_step(_button) -> None:
            fingers["command"] = command
            take_step(0, 0, 0)

        return set_and_step

    def button(label: str, handler, tooltip: str = "") -> widgets.Button:
        b = widgets.Button(description=label, tooltip=tooltip, layout=widgets.Layout(width="80px"))
        b.on_click(guarded(label, handler))
        return b

    def on_finish(_button) -> None:
        success = recorder.finish_episode()
        refresh(f"kept the episode ({'success' if success else 'no success'})")

    def on_discard(_button) -> None:
        recorder.discard()
        refresh("episode discarded")

    def on_save(_button) -> None:
        everything = recorder.save(file_box.value)
        refresh(f"saved: {file_box.value} now holds {everything.num_episodes} episode(s)")

    keys = HeldKeys()

    def key_step() -> bool:
        dx, dy, dz = motion_of(keys.held)
        return take_step(dx, dy, dz, scale=step_scale(keys.held, size.value))

    loop = ControlLoop(
        step=guarded("keyboard", key_step),
        keep_going=lambda: bool(keys),
        period_s=recorder.period_s,
    )

    def on_key(event: dict) -> None:
        if event.get("type") == "mouseleave":  # the keyboard is lost: a keyup would never come
            keys.release_all()
            return
        pressed = keys.handle(event)
        if pressed is None or pressed == FAST_KEY:
            return
        if pressed in FINGER_KEYS:
            fingers["command"] = FINGER_KEYS[pressed]
        if key_step():  # a tap is one step, at once
            loop.start()

    keyboard = _keyboard_events(cameras, guarded("keyboard", on_key))
    moves = widgets.GridBox(
        [
            button("+y", mover(0, 1, 0)),
            button("+x", mover(1, 0, 0)),
            button("up", mover(0, 0, 1)),
            button("-y", mover(0, -1, 0)),
            button("-x", mover(-1, 0, 0)),
            button("down", mover(0, 0, -1)),
            button("wait", mover(0, 0, 0), "one step without moving"),
        ],
        layout=widgets.Layout(grid_template_columns="repeat(3, 90px)"),
    )
    controls = widgets.HBox(
        [button("finish", on_finish), button("discard", on_discard), button("save", on_save), file_box]
    )
    finger_buttons = widgets.HBox(
        [
            button("open", fingers_to(1.0), "open the fingers, one step (o)"),
            button("close", fingers_to(-1.0), "close the fingers, one step (c)"),
        ]
    )
    help_text = widgets.HTML(KEY_HELP if keyboard is not None else _NO_KEYBOARD)
    refresh()
    panel = widgets.VBox(
        [
            cameras,
            status,
            message,
            help_text,
            widgets.HBox([moves, widgets.VBox([size, finger_buttons])]),
            controls,
        ]
    )
    panel.add_class("dh2-teleop")
    panel._dh2_keyboard = keyboard  # keep the event widget alive with the panel
    return panel


_NO_KEYBOARD = (
    "<span style='color:#a60'>Keyboard control needs ipyevents: pip install ipyevents==2.0.4, "
    "then restart JupyterLab. The buttons work without it.</span>"
)


def _keyboard_events(source, handler):
    """An ipyevents ``Event`` sending key presses and releases over ``source`` to ``handler``.

    ``None`` when ipyevents is not installed (the panel then says how to get it).

    ipyevents listens only while the pointer is over ``source`` (and stops the
    keys reaching JupyterLab's own shortcuts, such as ``c`` for "copy cell").
    """
    try:
        from ipyevents import Event
    except ImportError:
        return None
    events = Event(
        source=source, watched_events=["keydown", "keyup", "mouseleave"], prevent_default_action=True
    )
    events.on_dom_event(handler)
    return events
