"""fsgl: importance sampling with Floyd-Steinberg halftoning, an OpenGL renderer."""

from fsgl.errors import FsglError
from fsgl.scene import Camera, Environment, Scene, SceneObject, load_scene

__all__ = ["Camera", "Environment", "FsglError", "Scene", "SceneObject", "load_scene"]
__version__ = "0.1.0"
