"""``fsgl view --script FILE``: inputs fed through the window's own glfw callbacks.

One command a line; ``#`` starts a comment. Coordinates are window pixels from the
top-left corner, as glfw reports the cursor.

    key K                  press and release key K: a key name of the help ("2", "S",
                           "=", "[", "Esc"), optionally with modifiers ("shift+2")
    move X Y               the cursor to (X, Y)
    drag BUTTON DX DY [N]  press BUTTON (left, right, middle; "shift+left") at the cursor,
                           move it by (DX, DY) in N steps (default 8), release
    press BUTTON           press BUTTON at the cursor and hold it (a drag goes on while
                           `move`s follow, until `release`)
    release BUTTON         release BUTTON
    scroll DY              the wheel by DY steps (positive: toward the target)
    resize W H             resize the window (waits until glfw reports the new size)
    wait-frames N          wait until N frames are accumulated (or the render failed)
    sleep S                wait S seconds (the window live, frames rendering)
    screenshot             as the screenshot key
    grab FILE.png          write what the window shows (overlays included) to FILE.png
    quit                   as Esc
    close                  as the window's close button (glfw's window-should-close flag)

The viewer runs the commands between frames, in order; a command that waits blocks the
ones after it, never the window.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import glfw

from fsgl.errors import FsglError
from fsgl.viewer.keys import parse_key



class ScriptedViewer(Protocol):
    """What a script drives: the viewer's glfw callbacks and the state a command waits on
    (fsgl.viewer.app.Viewer; a protocol here, so that app imports script and not both ways)."""

    window: Any
    window_size: tuple[int, int]
    cursor: tuple[float, float]
    quitting: bool

    @property
    def error(self) -> str | None: ...
    @property
    def frames(self) -> int: ...
    @property
    def grab_pending(self) -> bool: ...
    def on_key(self, window: Any, key: int, scancode: int, action: int, mods: int) -> None: ...
    def on_cursor_pos(self, window: Any, x: float, y: float) -> None: ...
    def on_mouse_button(self, window: Any, button: int, action: int, mods: int) -> None: ...
    def on_scroll(self, window: Any, dx: float, dy: float) -> None: ...
    def screenshot(self) -> Any: ...
    def grab(self, path: Path) -> None: ...
    def quit(self) -> None: ...

RESIZE_TIMEOUT_S = 10.0
_BUTTONS = {"left": glfw.MOUSE_BUTTON_LEFT, "right": glfw.MOUSE_BUTTON_RIGHT, "middle": glfw.MOUSE_BUTTON_MIDDLE}
_ARITY = {"key": (1, 1), "move": (2, 2), "drag": (3, 4), "press": (1, 1), "release": (1, 1), "scroll": (1, 1),
          "resize": (2, 2), "wait-frames": (1, 1), "sleep": (1, 1), "screenshot": (0, 0), "grab": (1, 1),
          "quit": (0, 0), "close": (0, 0)}


@dataclass(frozen=True)
class Command:
    name: str
    args: tuple[str, ...]
    where: str   # "file:line" for errors


def parse_script(text: str, source: str = "<script>") -> list[Command]:
    commands = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        name, *args = line.split()
        where = f"{source}:{number}"
        if name not in _ARITY:
            raise FsglError(f"{where}: unknown command {name!r}; use one of {', '.join(_ARITY)}")
        lo, hi = _ARITY[name]
        if not lo <= len(args) <= hi:
            raise FsglError(f"{where}: {name} takes {lo if lo == hi else f'{lo} to {hi}'} arguments, got {len(args)}")
        command = Command(name, tuple(args), where)
        _check(command)
        commands.append(command)
    return commands


def load_script(path: Path) -> list[Command]:
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise FsglError(f"cannot read script {path}: {exc.strerror}") from None
    return parse_script(text, str(path))


def _number(command: Command, index: int, integer: bool = False) -> float:
    text = command.args[index]
    try:
        return int(text) if integer else float(text)
    except ValueError:
        kind = "a whole number" if integer else "a number"
        raise FsglError(f"{command.where}: {command.name} expects {kind}, got {text!r}") from None


def _button(command: Command) -> tuple[int, int]:
    text = command.args[0].lower()
    mods = 0
    if text.startswith("shift+"):
        mods, text = glfw.MOD_SHIFT, text[len("shift+"):]
    if text not in _BUTTONS:
        raise FsglError(f"{command.where}: unknown mouse button {command.args[0]!r}; use left, right or middle")
    return _BUTTONS[text], mods


def _check(command: Command) -> None:
    """Argument errors at load time, with the line, not halfway through a run."""
    if command.name == "key":
        try:
            parse_key(command.args[0])
        except FsglError as exc:
            raise FsglError(f"{command.where}: {exc}") from None
    elif command.name in ("press", "release"):
        _button(command)
    elif command.name == "drag":
        _button(command)
        _number(command, 1), _number(command, 2)
        if len(command.args) > 3 and _number(command, 3, integer=True) < 1:
            raise FsglError(f"{command.where}: drag needs at least 1 step")
    elif command.name in ("move", "scroll"):
        for i in range(len(command.args)):
            _number(command, i)
    elif command.name == "sleep":
        if not 0 <= _number(command, 0) < math.inf:
            raise FsglError(f"{command.where}: sleep needs a number of seconds >= 0")
    elif command.name in ("resize", "wait-frames"):
        for i in range(len(command.args)):
            if _number(command, i, integer=True) < 1:
                raise FsglError(f"{command.where}: {command.name} needs whole numbers >= 1")


class ScriptRunner:
    """Runs commands against a Viewer, calling the callbacks glfw would call."""

    def __init__(self, commands: list[Command]) -> None:
        self.commands = list(commands)
        self.position = 0
        self._resize_deadline: float | None = None
        self._sleep_until: float | None = None
        self._grab_requested = False

    @property
    def done(self) -> bool:
        return self.position >= len(self.commands)

    def step(self, viewer: ScriptedViewer) -> None:
        """Run commands until one has to wait or the script ends."""
        while not self.done and not viewer.quitting:
            command = self.commands[self.position]
            if not self._run(viewer, command):
                return
            self.position += 1

    def _run(self, viewer: ScriptedViewer, command: Command) -> bool:
        """Run ``command``; False while it waits."""
        handle = viewer.window.handle
        name = command.name
        if name == "key":
            key, mods = parse_key(command.args[0])
            viewer.on_key(handle, key, 0, glfw.PRESS, mods)
            viewer.on_key(handle, key, 0, glfw.RELEASE, mods)
        elif name == "move":
            viewer.on_cursor_pos(handle, _number(command, 0), _number(command, 1))
        elif name == "drag":
            button, mods = _button(command)
            dx, dy = _number(command, 1), _number(command, 2)
            steps = int(_number(command, 3, integer=True)) if len(command.args) > 3 else 8
            x0, y0 = viewer.cursor
            viewer.on_mouse_button(handle, button, glfw.PRESS, mods)
            for i in range(1, steps + 1):
                viewer.on_cursor_pos(handle, x0 + dx * i / steps, y0 + dy * i / steps)
            viewer.on_mouse_button(handle, button, glfw.RELEASE, mods)
        elif name in ("press", "release"):
            button, mods = _button(command)
            viewer.on_mouse_button(handle, button, glfw.PRESS if name == "press" else glfw.RELEASE, mods)
        elif name == "scroll":
            viewer.on_scroll(handle, 0.0, _number(command, 0))
        elif name == "resize":
            size = (int(_number(command, 0, True)), int(_number(command, 1, True)))
            if self._resize_deadline is None:
                glfw.set_window_size(handle, *size)
                self._resize_deadline = time.monotonic() + RESIZE_TIMEOUT_S
            if viewer.window_size != size:
                if time.monotonic() > self._resize_deadline:
                    raise FsglError(f"{command.where}: the window did not become {size[0]}x{size[1]} "
                                    f"(it is {viewer.window_size[0]}x{viewer.window_size[1]})")
                return False
            self._resize_deadline = None
        elif name == "wait-frames":
            return viewer.frames >= int(_number(command, 0, True)) or viewer.error is not None
        elif name == "sleep":
            if self._sleep_until is None:
                self._sleep_until = time.monotonic() + _number(command, 0)
            if time.monotonic() < self._sleep_until:
                return False
            self._sleep_until = None
        elif name == "screenshot":
            viewer.screenshot()
        elif name == "grab":
            if not self._grab_requested:
                viewer.grab(Path(command.args[0]))
                self._grab_requested = True
            if viewer.grab_pending:
                return False
            self._grab_requested = False
        elif name == "quit":
            viewer.quit()
        elif name == "close":
            glfw.set_window_should_close(handle, True)
        return True
