"""The optional `compare` dependencies (flip-evaluator, matplotlib): imported when used,
so that `fsgl render` works without them, and missing ones named in one line."""

from __future__ import annotations

import importlib
from types import ModuleType

from fsgl.errors import FsglError

EXTRAS = ("flip_evaluator", "matplotlib")


def extra(module: str) -> ModuleType:
    """A module of the optional `compare` dependencies, or a one-line FsglError naming it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise FsglError(f"fsgl compare needs the Python module {module}: "
                        "pip install 'fsgl[compare]' (flip-evaluator, matplotlib)") from None


def check_extras() -> None:
    """Fail before rendering, not after, when flip-evaluator or matplotlib is missing."""
    for module in EXTRAS:
        extra(module)
