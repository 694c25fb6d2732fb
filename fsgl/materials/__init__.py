"""Materials (fsgl/materials/material.py) and their BSDFs' numpy twins (bsdf.py, ggx.py),
mirrored in glsl/materials/."""

from fsgl.materials.material import (ALPHA_MODES, MATERIALS, TEXTURE_SLOT_DEFINES, TEXTURE_SLOTS, BsdfParams, Conductor,
                                     Diffuse, Material, Pbr, SpecularGlossiness, Texture, Unlit, coverage_texture,
                                     cut_out_texture, is_cut_out, lights_others, slot_is_srgb)

__all__ = ["ALPHA_MODES", "MATERIALS", "TEXTURE_SLOT_DEFINES", "TEXTURE_SLOTS", "BsdfParams", "Conductor", "Diffuse",
           "Material", "Pbr", "SpecularGlossiness", "Texture", "Unlit", "coverage_texture", "cut_out_texture", "is_cut_out", "lights_others", "slot_is_srgb"]
