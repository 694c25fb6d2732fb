"""The viewer's key table: the one list that the key handler, the help overlay, the
``--script`` ``key`` command and the docs' table (docs/guide/viewer.md) are made from, so they cannot drift.

A binding names a glfw key (and whether Shift is held), the action of
fsgl.viewer.state.ViewerState (or of the app: ``screenshot``, ``quit``) it runs, the
action's argument, and its help text. Bindings that share a ``group`` are one help row.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import glfw

from fsgl.errors import FsglError
from fsgl.sampling import SAMPLERS

EXPOSURE_STEP = 0.5   # stops per key press
DIVIDER_STEP = 0.05   # of the window width per key press


@dataclass(frozen=True)
class Binding:
    key: str            # the key's name as the help and --script write it: "2", "S", "=", "Esc"
    glfw_key: int
    shift: bool
    action: str
    argument: Any
    help: str
    group: str | None = None   # bindings of one group share a help row
    group_help: str | None = None

    @property
    def label(self) -> str:
        return f"Shift+{self.key}" if self.shift else self.key


SAMPLER_DIGITS = "1234567890"  # the registry's first ten samplers get a digit key each


def _sampler_keys() -> list[Binding]:
    names = list(SAMPLERS)[:len(SAMPLER_DIGITS)]
    digits = SAMPLER_DIGITS[:len(names)]
    span = f"{digits[0]}-{digits[-1]}" if len(digits) < 10 else "1-9, 0"
    rows = []
    for shift, action, what in ((False, "set_sampler", "sampler (the left one in split view)"),
                                (True, "set_split_sampler", "right-hand sampler of the split view")):
        group = f"Shift+{span}" if shift else span
        for digit, name in zip(digits, names):
            rows.append(Binding(digit, getattr(glfw, f"KEY_{digit}"), shift, action, name,
                                f"{what}: {name}", group=group, group_help=what))
    return rows


BINDINGS: tuple[Binding, ...] = (
    *_sampler_keys(),
    Binding("S", glfw.KEY_S, False, "toggle_split", None, "split view on/off (two samplers side by side)"),
    Binding("[", glfw.KEY_LEFT_BRACKET, False, "move_divider", -DIVIDER_STEP, "split divider left"),
    Binding("]", glfw.KEY_RIGHT_BRACKET, False, "move_divider", DIVIDER_STEP, "split divider right"),
    Binding("V", glfw.KEY_V, False, "cycle_visibility", None, "next visibility mode (exact, voxel, cube)"),
    Binding("=", glfw.KEY_EQUAL, False, "change_exposure", EXPOSURE_STEP, f"exposure up {EXPOSURE_STEP} stop"),
    Binding("-", glfw.KEY_MINUS, False, "change_exposure", -EXPOSURE_STEP, f"exposure down {EXPOSURE_STEP} stop"),
    Binding("M", glfw.KEY_M, False, "scale_spp", 2, "M (samples per pixel) x2"),
    Binding("M", glfw.KEY_M, True, "scale_spp", -2, "M (samples per pixel) /2"),
    Binding("G", glfw.KEY_G, False, "scale_grid", 2, "grid x2 along both axes (16x64 -> 32x128)"),
    Binding("G", glfw.KEY_G, True, "scale_grid", -2, "grid /2 along both axes"),
    Binding("R", glfw.KEY_R, False, "reset_camera", None, "reset the camera to the scene's"),
    Binding("P", glfw.KEY_P, False, "screenshot", None, "screenshot: EXR + PNG of the accumulated image"),
    Binding("O", glfw.KEY_O, False, "toggle_overlay", None, "status overlay on/off"),
    Binding("H", glfw.KEY_H, False, "toggle_help", None, "this help on/off"),
    Binding("Esc", glfw.KEY_ESCAPE, False, "quit", None, "quit (also Q or closing the window)"),
    Binding("Q", glfw.KEY_Q, False, "quit", None, "quit"),
)

MOUSE_HELP: tuple[tuple[str, str], ...] = (
    ("left drag", "orbit about the target (on the split divider: move it)"),
    ("right / middle / Shift+left drag", "pan"),
    ("wheel", "zoom (dolly toward the target)"),
)

_BY_KEY = {(b.glfw_key, b.shift): b for b in BINDINGS}
# Names the --script `key` command accepts for keys that are not letters or digits.
_SYMBOLS = {"=": "EQUAL", "-": "MINUS", "[": "LEFT_BRACKET", "]": "RIGHT_BRACKET", ",": "COMMA",
            ".": "PERIOD", "/": "SLASH", "esc": "ESCAPE", "escape": "ESCAPE", "space": "SPACE",
            "tab": "TAB", "enter": "ENTER"}


def binding_for(glfw_key: int, mods: int) -> Binding | None:
    """The binding a key press with modifier bits ``mods`` runs (Ctrl/Alt: none)."""
    if mods & (glfw.MOD_CONTROL | glfw.MOD_ALT | glfw.MOD_SUPER):
        return None
    return _BY_KEY.get((glfw_key, bool(mods & glfw.MOD_SHIFT)))


def parse_key(text: str) -> tuple[int, int]:
    """``"2"``, ``"S"``, ``"shift+M"``, ``"="``, ``"Esc"``, ``"F1"`` -> (glfw key, mods)."""
    mods, name = 0, text
    if "+" in text and len(text) > 1:
        prefix, name = text.rsplit("+", 1) if not text.endswith("+") else (text[:-2], "+")
        for part in prefix.lower().split("+"):
            bit = {"shift": glfw.MOD_SHIFT, "ctrl": glfw.MOD_CONTROL, "alt": glfw.MOD_ALT}.get(part)
            if bit is None:
                raise FsglError(f"unknown modifier {part!r} in key {text!r}; use shift, ctrl or alt")
            mods |= bit
    symbol = _SYMBOLS.get(name.lower(), name.upper())
    key = getattr(glfw, f"KEY_{symbol}", None)
    if not isinstance(key, int) or not name:
        raise FsglError(f"unknown key {text!r}; write a letter, a digit, F1-F12, or one of "
                        f"{' '.join(sorted(_SYMBOLS))}")
    return key, mods


def help_rows(per_line: int = 4) -> list[tuple[str, str]]:
    """(keys, what they do) for every binding, then the mouse. A group is one row and the
    list of its keys' arguments ("1 brdf  2 resample ..."), unless the group before it
    listed the same."""
    rows: list[tuple[str, str]] = []
    done: set[str] = set()
    last_listing: list[str] = []
    for b in BINDINGS:
        if b.group is None:
            rows.append((b.label, b.help))
            continue
        if b.group in done:
            continue
        done.add(b.group)
        rows.append((b.group, b.group_help or b.help))
        listing = [f"{m.key} {m.argument}" for m in BINDINGS if m.group == b.group]
        if listing != last_listing:
            rows += [("", "   ".join(listing[i:i + per_line])) for i in range(0, len(listing), per_line)]
            last_listing = listing
    return rows + list(MOUSE_HELP)
