"""Materials (fsgl/materials/material.py) and their BSDFs' numpy twins (bsdf.py, ggx.py),
mirrored in glsl/materials/."""

from fsgl.materials.material import (MATERIALS, TEXTURE_SLOT_DEFINES, TEXTURE_SLOTS, BsdfParams, Conductor, Diffuse,
                                     Material, Pbr, Texture, Unlit)

__all__ = ["MATERIALS", "TEXTURE_SLOT_DEFINES", "TEXTURE_SLOTS", "BsdfParams", "Conductor", "Diffuse", "Material", "Pbr", "Texture", "Unlit"]
