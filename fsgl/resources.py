"""Where glsl/ and assets/ live: beside the package in a checkout, inside it in a wheel."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def _data_dir(name: str) -> Path:
    installed = _PACKAGE / "_data" / name  # wheel: force-included package data
    if installed.is_dir():
        return installed
    return _PACKAGE.parent / name  # source checkout / editable install


GLSL_DIR = _data_dir("glsl")
ASSETS_DIR = _data_dir("assets")
DEFAULT_SCENE = ASSETS_DIR / "scenes" / "default.toml"
GLOSSY_SCENE = ASSETS_DIR / "scenes" / "glossy.toml"  # the default scene in metal and plastic (materials)
