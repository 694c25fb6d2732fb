"""fsgl: importance sampling with Floyd-Steinberg halftoning, an OpenGL renderer.

    import fsgl
    scene = fsgl.load_scene("bunny.obj")          # a .toml scene, a dict, or a model file
    image = fsgl.render(scene, sampler="fs", spp=32)

The names are loaded on first use, so that ``import fsgl`` stays cheap: trimesh (scenes,
meshes) and moderngl (the renderer) take seconds to import.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from fsgl.errors import FsglError

if TYPE_CHECKING:
    from fsgl.lights import Light
    from fsgl.model import load_scene, scene_from_model
    from fsgl.render_hooks import RenderHooks
    from fsgl.renderer import Renderer, render
    from fsgl.scene import Camera, Environment, Scene, SceneObject
    from fsgl.scene_writer import save_scene
    from fsgl.settings import RenderSettings

__all__ = ["Camera", "Environment", "FsglError", "Light", "RenderHooks", "RenderSettings", "Renderer", "Scene",
           "SceneObject", "__version__", "load_scene", "render", "save_scene", "scene_from_model"]


def __getattr__(name: str) -> Any:
    """The public names other than FsglError, imported when first asked for (PEP 562)."""
    if name in ("Camera", "Environment", "Scene", "SceneObject"):
        from fsgl import scene as module
    elif name == "Light":
        from fsgl import lights as module
    elif name in ("load_scene", "scene_from_model"):
        from fsgl import model as module
    elif name in ("Renderer", "render"):
        from fsgl import renderer as module
    elif name == "save_scene":
        from fsgl import scene_writer as module
    elif name == "RenderSettings":
        from fsgl import settings as module
    elif name == "RenderHooks":
        from fsgl import render_hooks as module
    elif name == "__version__":
        globals()[name] = _version()
        return globals()[name]
    else:
        raise AttributeError(f"module 'fsgl' has no attribute {name!r}")
    value = getattr(module, name)
    globals()[name] = value  # later lookups find it without this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


def _version() -> str:
    """The installed distribution's version; in a source checkout that is not installed,
    the version its pyproject.toml declares."""
    from importlib import metadata
    from pathlib import Path

    try:
        return metadata.version("fsgl")
    except metadata.PackageNotFoundError:
        pass
    pyproject = Path(__file__).resolve().parent.parent / "pyproject.toml"
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    try:
        project = tomllib.loads(pyproject.read_text(encoding="utf-8")).get("project", {})
    except (OSError, ValueError):
        project = {}
    version = project.get("version") if project.get("name") == "fsgl" else None
    return str(version) if version else "0+unknown"
