"""The command line's argparse pieces: value parsers, one-line errors, shared options.

`fsgl render`, `fsgl view` and `fsgl compare` add the options they share with the
functions here, so that each option has one spelling, one parser, one default (from
fsgl/defaults.py) and one list of choices (from the sampler and visibility registries);
they load the scene those options name with load_scene_argument.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from fsgl.aovs import check_aovs
from fsgl.defaults import DEFAULT_AA, DEFAULT_GRID, DEFAULT_SAMPLER, DEFAULT_SEED, DEFAULT_VISIBILITY
from fsgl.errors import FsglError
from fsgl.model import DEFAULT_UP, MODEL_SUFFIXES, UP_ROTATIONS, is_model_file, load_scene, up_rotation
from fsgl.resources import DEFAULT_SCENE
from fsgl.gl.context import BACKENDS, DEVICE_VARIABLE, GL_VARIABLE
from fsgl.sampling import SAMPLERS
from fsgl.scene import Environment, Scene
from fsgl.scene_writer import save_scene
from fsgl.visibility import MODES

GRID_TEXT = f"{DEFAULT_GRID[0]}x{DEFAULT_GRID[1]}"


# The examples that end each command's --help (Parser's ``examples``): what to type next.
EXAMPLES = {
    "fsgl": """\
  fsgl render                                   # the default scene to fsgl.png
  fsgl render assets/meshes/torus_knot.ply -o knot.png --sampler mis
  fsgl render --help                            # a command's options and examples

`fsgl` alone is `fsgl render`. The guide: docs/index.md (`pip install -e '.[docs]'` and
`mkdocs serve` to read it as a site).""",
    "render": """\
  fsgl render                                   # the default scene, fs-product M = 32, to fsgl.png
  fsgl render assets/meshes/torus_knot.ply --sampler mis --spp 64 -o knot.png -o knot.exr
  fsgl render assets/scenes/default.toml --env assets/env/overcast.exr --aov depth,normal -o frame.exr""",
    "view": """\
  fsgl view                                     # the default scene; H lists the keys
  fsgl view assets/meshes/torus_knot.ply --split --split-sampler brdf
  xvfb-run -a fsgl view --script session.txt    # scripted, without a display""",
    "export": """\
  fsgl export mitsuba assets/scenes/default.toml default.xml   # and its meshes, beside it
  fsgl export mitsuba assets/meshes/torus_knot.ply knot.xml --spp 1024 --no-ground""",
    "compare": """\
  fsgl compare --samplers mis,fs,fs-product --width 256 --height 192
  fsgl compare assets/meshes/torus_knot.ply --env assets/env/night.exr --spp 8 --reference-spp 1024
  fsgl compare --width 256 --height 192 --convergence 8,32,128 --out-dir out/fig1   # the docs' Figure 1""",
    "info": """\
  fsgl info                                     # EGL (or OSMesa), the device, the driver's limits
  fsgl info model.glb                           # ... and the model's cameras (render --camera N)
  CUDA_VISIBLE_DEVICES=1 fsgl info              # which EGL device a GPU job would use""",
    "batch": """\
  fsgl batch sweep.toml --out-dir out/sweep     # local worker processes, one per core
  fsgl batch sweep.toml --ray --out-dir out/sweep               # Ray actors (pip install 'fsgl[ray]')
  fsgl batch dataset.toml --out-dir out/duck    # a data set: frames, transforms.json, coco.json, bop/""",
}


class Parser(argparse.ArgumentParser):
    """argparse with fsgl's one-line errors instead of a usage dump, and ``examples``: text
    printed as it is (not re-wrapped) at the end of --help."""

    def __init__(self, *args: Any, examples: str | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.examples = examples

    def format_help(self) -> str:
        text = super().format_help()
        return f"{text}\nexamples:\n{self.examples}\n" if self.examples else text

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"fsgl: {message} (see {self.prog} --help)\n")

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[override]
        """As argparse's, with ``--up -z`` read as ``--up=-z``: argparse takes any value that
        starts with '-' and is not a number for an option of its own."""
        args = list(sys.argv[1:] if args is None else args)
        attached: list[str] = []
        for arg in args:
            if attached and attached[-1] == "--up" and arg.lower() in UP_ROTATIONS:
                attached[-1] = f"--up={arg}"
            else:
                attached.append(arg)
        return super().parse_known_args(attached, namespace)


# -- value parsers (argparse types) --------------------------------------------------------------
def parse_grid(text: str) -> tuple[int, int]:
    """``"16x64"`` -> (16, 64); at least 2 cells."""
    parts = text.lower().split("x")
    try:
        r1, r2 = (int(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected R1xR2 such as 16x64, got {text!r}") from None
    if r1 < 1 or r2 < 1 or r1 * r2 < 2:
        raise argparse.ArgumentTypeError(f"a grid needs at least 2 cells, got {text!r}")
    return r1, r2


def _whole_number(text: str, least: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < least:
        raise argparse.ArgumentTypeError(f"must be at least {least}, got {value}")
    return value


def positive_int(text: str) -> int:
    return _whole_number(text, 1)


def non_negative_int(text: str) -> int:
    return _whole_number(text, 0)


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def parse_spp_list(text: str) -> tuple[int, ...]:
    """``"8,16,32"`` -> (8, 16, 32), sorted, each at least 1."""
    try:
        values = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected whole numbers such as 8,16,32, got {text!r}") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected sample counts of at least 1, got {text!r}")
    return tuple(sorted(set(values)))


def parse_up(text: str) -> str:
    """An up axis name (fsgl.model.UP_ROTATIONS), refused while the options are parsed,
    before any output folder is made."""
    try:
        up_rotation(text)
    except FsglError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text.strip().lower()


def parse_aov_list(text: str) -> tuple[str, ...]:
    """``"depth,normal"`` -> ("depth", "normal"): names of fsgl.aovs.AOVS, each once."""
    try:
        return check_aovs(text)
    except FsglError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


# -- options shared by render, view and compare ---------------------------------------------------
def add_scene_argument(parser: argparse.ArgumentParser) -> None:
    """SCENE (a scene file or a model), ``--no-ground``, ``--up`` and ``--save-scene``;
    load_scene_argument reads them. ``--up`` is checked by fsgl.model.up_rotation, so that
    the API and the command line refuse the same names with the same one line."""
    parser.add_argument("scene", nargs="?", type=Path, default=None, metavar="SCENE",
                        help=f"a scene file (.toml) or a model ({' '.join(MODEL_SUFFIXES)}), framed "
                             f"automatically on a ground (default: the embedded default scene)")
    add_model_options(parser)
    parser.add_argument("--camera", default=None, metavar="N|NAME",
                        help="a glTF model's own camera (its index, from 0, or its name; fsgl info MODEL "
                             "lists them) instead of the automatic framing")
    parser.add_argument("--save-scene", type=Path, metavar="OUT.toml",
                        help="write the scene used (the model's, with every option applied) as a "
                             "scene file, to edit and render again")


def add_model_options(parser: argparse.ArgumentParser) -> None:
    """``--no-ground`` and ``--up``: how a model file becomes a scene (render, view, compare
    through add_scene_argument, and export)."""
    parser.add_argument("--no-ground", action="store_true", help="a model without the ground under it")
    parser.add_argument("--up", type=parse_up, default=DEFAULT_UP, metavar="|".join(UP_ROTATIONS),
                        help=f"the model's up axis, turned to +Y before framing (default {DEFAULT_UP}, "
                             f"glTF's; most STL and CAD files are +z)")


def load_scene_argument(args: argparse.Namespace, env: Path | None = None) -> Scene:
    """The scene that add_scene_argument's options name, with ``--width``/``--height``, the
    map ``env`` (render and view pass ``--env``; compare the first of its maps, so that its
    rows and its saved scene follow the same rule) and ``--env-rotation``/``--env-scale``
    applied (given_environment); saved to ``--save-scene`` if given. One function for
    render, view and compare."""
    scene = load_scene(args.scene or DEFAULT_SCENE, ground=not args.no_ground,
                       width=getattr(args, "width", None), height=getattr(args, "height", None), up=args.up,
                       camera=args.camera)
    environment = given_environment(scene.environment, is_model_file(args.scene), env,
                                    getattr(args, "env_rotation", None), getattr(args, "env_scale", None))
    scene = replace(scene, environment=environment)
    if args.save_scene is not None:
        for written in save_scene(scene, args.save_scene):
            print(f"wrote {written}")
    return scene


def given_environment(environment: Environment, model: bool, env: Path | None,
                      rotation: float | None, scale: float | None) -> Environment:
    """``environment`` (the scene's) with the map ``env`` and the ``rotation`` and ``scale``
    given (None: not given).

    On a model the map comes at rotation 0 and scale 1: the default sky's scale 0.3 is
    chosen for that sky and is no part of the model, so a user's map keeps its radiance. A
    scene file's map is the file's choice: ``env`` replaces only its path (or constant).
    """
    if env is not None:
        environment = Environment(path=env) if model else replace(environment, path=env, constant=None)
    if rotation is not None:
        environment = replace(environment, rotation_deg=rotation)
    if scale is not None:
        environment = replace(environment, scale=scale)
    return environment


def add_sampler_option(parser: argparse.ArgumentParser, what: str = "sampler",
                       flag: str = "--sampler", default: str = DEFAULT_SAMPLER) -> None:
    parser.add_argument(flag, default=default, choices=list(SAMPLERS), help=f"{what} (default {default})")


def add_spp_option(parser: argparse.ArgumentParser, default: int | None, help: str) -> None:
    """``--spp`` (M); ``default`` None: the sampler's own default M."""
    parser.add_argument("--spp", type=positive_int, default=default, help=help)


def add_grid_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--grid", type=parse_grid, default=DEFAULT_GRID, help=f"R1xR2 grid (default {GRID_TEXT})")


def add_visibility_option(parser: argparse.ArgumentParser, what: str = "shadow test") -> None:
    parser.add_argument("--visibility", default=DEFAULT_VISIBILITY, choices=list(MODES),
                        help=f"{what} (default {DEFAULT_VISIBILITY})")


def add_aa_option(parser: argparse.ArgumentParser, how: str = "edge pixels are box-filtered over N "
                                                                   "sub-pixel positions") -> None:
    """``--aa N``: anti-aliasing's sub-pixel positions (checked by fsgl.settings.check_aa)."""
    parser.add_argument("--aa", type=int, default=DEFAULT_AA, metavar="N",
                        help=f"anti-aliasing: {how}; 1 shades pixel centres only (default {DEFAULT_AA})")


def add_seed_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED,
                        help=f"seed of the random samplers (default {DEFAULT_SEED})")


def add_size_options(parser: argparse.ArgumentParser, what: str = "image") -> None:
    """``--width`` and ``--height``, None unless given (the scene's camera decides)."""
    for side in ("width", "height"):
        parser.add_argument(f"--{side}", type=positive_int, help=f"{what} {side} (default: the scene camera's)")


def add_exposure_option(parser: argparse.ArgumentParser, what: str = "exposure") -> None:
    parser.add_argument("--exposure", type=finite_float, default=0.0, help=f"{what} in stops")


def add_environment_options(parser: argparse.ArgumentParser) -> None:
    """``--env``, ``--env-rotation``, ``--env-scale``: overrides of the scene's environment."""
    parser.add_argument("--env", type=Path, help="environment map, overrides the scene's")
    parser.add_argument("--env-rotation", type=finite_float, help="rotation_deg, overrides the scene's")
    parser.add_argument("--env-scale", type=finite_float, help="scale, overrides the scene's")


def add_gl_options(parser: argparse.ArgumentParser, what: str = "the headless OpenGL context") -> None:
    """``--gl`` and ``--device``, None unless given (fsgl.gl.context: variables, then defaults)."""
    parser.add_argument("--gl", choices=list(BACKENDS), default=None,
                        help=f"{what}: EGL or OSMesa (default {GL_VARIABLE}, else egl, "
                             f"and osmesa where EGL cannot start)")
    parser.add_argument("--device", type=non_negative_int, default=None,
                        help=f"EGL device of {what} (default {DEVICE_VARIABLE}, else the GPU that "
                             f"CUDA_VISIBLE_DEVICES gives, else 0; `fsgl info` lists them)")
