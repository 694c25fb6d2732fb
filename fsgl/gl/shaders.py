"""The single GLSL loader for every pass.

Conventions (after moderngl-window): ``#version`` is the first line of a stage file;
``#define``s given by the caller are injected right after it; ``#include "file"`` is
resolved relative to the including file, then to the glsl/ root, recursively with a depth
limit, each file at most once per stage (include guards for free). ``#include NAME`` takes
the file from the caller: a define whose value is an :class:`IncludeFile` (the lighting
pass includes the chosen sampler's file this way); such defines are not written as
``#define``. ``#line`` directives map every line back to its file, so a compile error
names ``glsl/<file>:<line>``.
Programs are cached per context, keyed by their expanded stage texts: the same source and
defines compile once per context however many passes or Renderers ask for them (llvmpipe
takes up to a second a program). The cache owns them: callers release their vertex arrays
and buffers, never a program.
The file is encoded in the line number itself (``index * LINE_BASE + line``) rather than
in ``#line``'s source-string number, which Mesa does not report reliably.
"""

from __future__ import annotations

import re
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import moderngl

from fsgl.errors import FsglError
from fsgl.gl.context import make_current
from fsgl.gl.bindings import GLSL_DEFINES as BINDING_DEFINES
from fsgl.passes.gbuffer_layout import GLSL_DEFINES as GBUFFER_DEFINES
from fsgl.resources import GLSL_DIR
from fsgl.shared_constants import GLSL_DEFINES as SHARED_DEFINES

MAX_INCLUDE_DEPTH = 16
LINE_BASE = 100_000  # lines per file slot in the #line encoding

# The tables whose names every program gets as #defines, by the file that writes them.
TABLES: dict[str, Mapping[str, int | float | str]] = {
    "fsgl/gl/bindings.py": BINDING_DEFINES,
    "fsgl/passes/gbuffer_layout.py": GBUFFER_DEFINES,
    "fsgl/shared_constants.py": SHARED_DEFINES,
}
TABLE_DEFINES: dict[str, int | float | str] = {name: value for table in TABLES.values()
                                               for name, value in table.items()}


class IncludeFile(str):
    """A define's value that names a GLSL file (relative to glsl/) for ``#include NAME``."""


DefineValue = int | float | bool | str | IncludeFile

_INCLUDE = re.compile(r'^\s*#\s*include\s+(?:"(?P<file>[^"]+)"|(?P<define>[A-Za-z_]\w*))\s*$')
_VERSION = re.compile(r"^\s*#\s*version\b")
# Mesa: "0:12(3): error: ..."; NVIDIA: "0(12) : error C1008: ..."; AMD: "ERROR: 0:12: ..."
_LOG_LINE = re.compile(
    r"(?:(?P<mesa_src>\d+):(?P<mesa_line>\d+)\(\d+\)"
    r"|(?P<nv_src>\d+)\((?P<nv_line>\d+)\)"
    r"|ERROR: (?P<amd_src>\d+):(?P<amd_line>\d+))\s*:\s*(?P<msg>.*)"
)


def format_define(value: DefineValue) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        text = repr(value)
        return text if any(c in text for c in ".eEn") else text + ".0"
    return str(value)


@dataclass
class ShaderSource:
    """One stage's expanded text and the table of files its ``#line`` numbers refer to."""

    text: str
    files: list[Path] = field(default_factory=list)

    def describe(self, reported_line: int) -> str:
        index, line = divmod(reported_line, LINE_BASE)
        path = self.files[index] if 0 <= index < len(self.files) else None
        if path is None:
            return f"<generated>:{reported_line}"
        try:
            shown = path.relative_to(GLSL_DIR.parent)
        except ValueError:
            shown = path
        return f"{shown}:{line}"


AnyProgram = moderngl.Program | moderngl.ComputeShader
# Per context: the programs built on it, by (kind, stage texts). Weak keys: a context that
# is gone takes its programs with it.
_PROGRAMS: "weakref.WeakKeyDictionary[moderngl.Context, dict[tuple[str, ...], AnyProgram]]" = \
    weakref.WeakKeyDictionary()


def programs_of(ctx: moderngl.Context) -> dict[tuple[str, ...], AnyProgram]:
    """The program cache of ``ctx``: (kind, stage texts) -> the program built from them."""
    cache = _PROGRAMS.get(ctx)
    if cache is None:
        cache = _PROGRAMS[ctx] = {}
    return cache


class ShaderLoader:
    """Builds moderngl programs from files under ``root`` (default: the shipped glsl/);
    every program gets the names of ``TABLES`` as #defines: the binding numbers of
    fsgl/gl/bindings.py, the G-buffer locations of fsgl/passes/gbuffer_layout.py and the
    constants of fsgl/shared_constants.py."""

    def __init__(self, ctx: moderngl.Context, root: Path = GLSL_DIR) -> None:
        self.ctx = ctx
        self.root = Path(root)

    # -- source expansion -------------------------------------------------------------
    def source(self, name: str, defines: Mapping[str, DefineValue] | None = None) -> ShaderSource:
        path = self._resolve(name, self.root)
        lines = _read(path).splitlines()
        if not lines or not _VERSION.match(lines[0]):
            raise FsglError(f"{path}:1: a shader stage must start with #version")
        out = ShaderSource(text="", files=[path])
        body: list[str] = [lines[0]]
        includes = {k: v for k, v in (defines or {}).items() if isinstance(v, IncludeFile)}
        for key, value in (defines or {}).items():
            if key in includes:
                continue
            body.append(f"#define {key} {format_define(value)}")
        body.append("#line 2")
        included: set[Path] = {path}
        self._expand(path, lines[1:], 2, 0, body, out, included, includes, depth=0)
        out.text = "\n".join(body) + "\n"
        return out

    def _expand(self, path: Path, lines: list[str], first_line: int, index: int,
                body: list[str], out: ShaderSource, included: set[Path], includes: Mapping[str, str],
                depth: int) -> None:
        for number, line in enumerate(lines, start=first_line):
            match = _INCLUDE.match(line)
            if not match:
                body.append(line)
                continue
            if depth >= MAX_INCLUDE_DEPTH:
                raise FsglError(f"{path}:{number}: #include nested deeper than {MAX_INCLUDE_DEPTH}")
            child_name = match.group("file")
            if child_name is None:
                child_name = includes.get(match.group("define"))
                if child_name is None:
                    raise FsglError(f"{path}:{number}: #include {match.group('define')}: "
                                    f"the program's defines name no file for it")
            child = self._resolve(child_name, path.parent, where=f"{path}:{number}")
            if child not in included:
                included.add(child)
                out.files.append(child)
                child_index = len(out.files) - 1
                body.append(f"#line {child_index * LINE_BASE + 1}")
                self._expand(child, _read(child).splitlines(), 1, child_index,
                             body, out, included, includes, depth + 1)
            body.append(f"#line {index * LINE_BASE + number + 1}")

    def _resolve(self, name: str, base: Path, where: str | None = None) -> Path:
        for candidate in (base / name, self.root / name):
            if candidate.is_file():
                return candidate.resolve()
        prefix = f"{where}: " if where else ""
        raise FsglError(f"{prefix}shader file not found: {name} (looked in {base} and {self.root})")

    # -- programs -----------------------------------------------------------------------
    def program(self, vertex: str, fragment: str,
                defines: Mapping[str, DefineValue] | None = None) -> moderngl.Program:
        """The program of these stages and defines, built once per context (the context's
        cache owns it: do not release it)."""
        defines = with_bindings(defines)
        stages = {"vertex_shader": self.source(vertex, defines),
                  "fragment_shader": self.source(fragment, defines)}
        key = ("program", stages["vertex_shader"].text, stages["fragment_shader"].text)
        cache = programs_of(self.ctx)
        if key not in cache:
            make_current(self.ctx)  # built on its own context, whichever another caller left current
            try:
                program = self.ctx.program(**{k: s.text for k, s in stages.items()})
            except moderngl.Error as exc:
                raise self._error(str(exc), list(stages.values()), f"{vertex} + {fragment}") from None
            program.extra = f"{vertex} + {fragment}"  # its label in errors (fsgl.gl.uniforms)
            cache[key] = program
        return cache[key]

    def compute(self, name: str, defines: Mapping[str, DefineValue] | None = None) -> moderngl.ComputeShader:
        """The compute shader of ``name`` and defines, built once per context (the
        context's cache owns it: do not release it)."""
        src = self.source(name, with_bindings(defines))
        key = ("compute", src.text)
        cache = programs_of(self.ctx)
        if key not in cache:
            make_current(self.ctx)
            try:
                program = self.ctx.compute_shader(src.text)
            except moderngl.Error as exc:
                raise self._error(str(exc), [src], name) from None
            program.extra = name  # its label in errors (fsgl.gl.uniforms)
            cache[key] = program
        return cache[key]

    @staticmethod
    def _error(log: str, stages: list[ShaderSource], what: str) -> FsglError:
        """Turn a driver log into one line naming the original file and line."""
        # moderngl heads each stage's log with the stage's name.
        by_name = dict(zip(["vertex_shader", "fragment_shader"], stages))
        current = stages[0]
        found: list[tuple[bool, str]] = []  # (a warning, the message at its file:line)
        for raw in log.splitlines():
            text = raw.strip()
            current = by_name.get(text, current)
            match = _LOG_LINE.search(text)
            if not match:
                continue
            line = match.group("mesa_line") or match.group("nv_line") or match.group("amd_line")
            message = match.group("msg").strip()
            found.append((message.lower().startswith("warning"), f"{current.describe(int(line))}: {message}"))
        if not found:
            detail = " ".join(log.split())
            return FsglError(f"GLSL program {what} failed to build: {detail}")
        found.sort(key=lambda entry: entry[0])  # the first error, not a warning before it
        more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
        return FsglError(found[0][1] + more)


def with_bindings(defines: Mapping[str, DefineValue] | None) -> dict[str, DefineValue]:
    """The caller's defines, then the names of ``TABLES`` that every program gets
    (``BINDING_LIGHTS``, ``GBUFFER_LOCATION_NORMAL``, ``STREAM_ENV``, ...); those names
    are the tables' alone."""
    given = dict(defines or {})
    for source, table in TABLES.items():
        taken = sorted(given.keys() & table.keys())
        if taken:
            raise FsglError(f"{', '.join(taken)}: defined by {source} for every program, not by a caller")
    return {**given, **TABLE_DEFINES}


def _read(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except OSError as exc:
        raise FsglError(f"cannot read shader {path}: {exc.strerror}") from None
