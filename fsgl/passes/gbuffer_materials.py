"""The G-buffer pass's materials: per object, the uniforms of its BSDF parameters and its
textures on their units (glsl/gbuffer/material.glsl reads them).

Textures are uploaded once each (a texture shared by objects, once) with a full mip chain,
trilinear (the shader filters anisotropically over the triangle's footprint), at the image's precision: an 8-bit image
as RGBA8, its colour and emission slots as sRGB textures so that the driver decodes them
before filtering (glTF's rule); a 16-bit image as RGBA16, or, in a colour slot, decoded
here into RGBA16F (OpenGL has no 16-bit sRGB format); a float image (EXR, HDR: linear) as
RGBA16F, or RGBA32F where a value passes half's range. A slot an object lacks is left out
of the program variant it is drawn with (``slots_read``): it reads white, and its factor
alone remains. A texture's gutters are filled before its mip chain is built
(fsgl/passes/uv_islands.py).
"""

from __future__ import annotations

import moderngl
import numpy as np

from fsgl.gl.bindings import TEXTURE_UNITS
from fsgl.gl.uniforms import set_uniform
from fsgl.materials import (ALPHA_MODES, TEXTURE_SLOTS, Material, Pbr, SpecularGlossiness, Texture, Unlit, is_cut_out,
                            slot_is_srgb)
from fsgl.materials.material import PBR_LIKE

GL_SRGB8_ALPHA8 = 0x8C43
GL_RGBA8 = 0x8058


def slot_unit(slot: str) -> int:
    return TEXTURE_UNITS[f"UNIT_TEXTURE_{slot.upper()}"]


class MaterialDraws:
    """Binds object ``i``'s material for its draw."""

    def __init__(self, ctx: moderngl.Context, materials: tuple[Material, ...],
                 replacements: dict[int, Texture] | None = None) -> None:
        """``replacements``: what to upload instead of a texture (by id): its gutters filled."""
        self.ctx = ctx
        self.materials = materials
        self._replacements = replacements or {}
        self._textures: dict[tuple[int, bool], moderngl.Texture] = {}

    def _upload(self, texture: Texture, srgb: bool) -> moderngl.Texture:
        key = (id(texture), srgb)
        if key not in self._textures:
            texture = self._replacements.get(id(texture), texture)
            height, width = texture.pixels.shape[:2]
            # Row 0 of the image is the texture's row t = 0: glTF's uv (0, 0) is its top left.
            if texture.pixels.dtype == np.uint8:
                gl_texture = self.ctx.texture((width, height), 4, texture.rgba().tobytes(),
                                              internal_format=GL_SRGB8_ALPHA8 if srgb else GL_RGBA8)
            elif texture.pixels.dtype == np.uint16 and not srgb:
                gl_texture = self.ctx.texture((width, height), 4, texture.rgba().tobytes(), dtype="nu2")
            else:
                wide = texture.channel_bytes == 4
                values = texture.linear(srgb).astype(np.float32 if wide else np.float16)
                gl_texture = self.ctx.texture((width, height), 4, values.tobytes(), dtype="f4" if wide else "f2")
            gl_texture.build_mipmaps()
            gl_texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
            # Anisotropy is the shader's (material.glsl's anisotropic_texture): the driver's own
            # may ignore textureGrad's footprint (llvmpipe does).
            gl_texture.anisotropy = 1.0
            # moderngl sets GL_REPEAT or GL_CLAMP_TO_EDGE; mirrored_repeat is clamped here and
            # mirrored in the shader (material_mirrored), exact: a mirror's edge repeats its
            # edge texel, as clamping does.
            gl_texture.repeat_x = texture.wrap[0] == "repeat"
            gl_texture.repeat_y = texture.wrap[1] == "repeat"
            self._textures[key] = gl_texture
        return self._textures[key]

    def upload_all(self) -> None:
        """Upload every material's textures now, rather than at their first draw: a scene's
        upload is paid (and a texture the driver refuses is refused) when its pass is built."""
        for material in self.materials:
            textures = material.gpu_textures()
            for slot in TEXTURE_SLOTS:
                if slot in textures:
                    self._upload(textures[slot], slot_is_srgb(material, slot))

    def slots_read(self, index: int, has_tangents: bool) -> int:
        """The textures that object ``index``'s draw reads, bit k for TEXTURE_SLOTS' slot k:
        the G-buffer program variant it is drawn with (MATERIAL_TEXTURES,
        glsl/gbuffer/material.glsl). A normal map needs the mesh's tangents."""
        textures = self.materials[index].gpu_textures()
        return sum(1 << k for k, slot in enumerate(TEXTURE_SLOTS)
                   if slot in textures and (slot != "normal" or has_tangents))

    def bind(self, program: moderngl.Program, index: int, slots: int) -> None:
        """Set object ``index``'s uniforms on ``program``, the variant that reads ``slots``
        (``slots_read``), and put those textures on their units."""
        material = self.materials[index]
        params = material.gpu()
        textures = material.gpu_textures()
        reads = {slot: bool(slots >> k & 1) for k, slot in enumerate(TEXTURE_SLOTS)}
        set_uniform(program, "material_kind", params.kind)
        specular_glossiness = isinstance(material, SpecularGlossiness)
        # A specular-glossiness material's c_diff is made in the shader, of its textures too.
        set_uniform(program, "material_color", material.diffuse if specular_glossiness else params.color)
        set_uniform(program, "material_metallic", params.metallic)
        if not reads["metallic_roughness"]:  # that texture's roughness replaces the factor's alpha
            set_uniform(program, "material_alpha", params.alpha)
        set_uniform(program, "material_emission", params.emission)
        set_uniform(program, "material_specular", params.specular)
        set_uniform(program, "material_glossiness", material.glossiness if specular_glossiness else 1.0)
        pbr = isinstance(material, PBR_LIKE)
        set_uniform(program, "material_unlit", isinstance(material, Unlit))
        if "material_alpha_mode" in program:  # a scene with cut-out materials (coverage.glsl)
            cut_out = is_cut_out(material)
            set_uniform(program, "material_alpha_mode", ALPHA_MODES.index(material.alpha_mode) if cut_out else 0)
            set_uniform(program, "material_alpha_cutoff", material.alpha_cutoff if cut_out else 0.5)
            set_uniform(program, "material_base_alpha", material.base_alpha if cut_out else 1.0)
        if not slots:
            return  # the variant that reads no texture has none of the uniforms below
        if reads["metallic_roughness"]:  # the roughness factor multiplies that texture alone
            set_uniform(program, "material_roughness", material.roughness if isinstance(material, Pbr) else 1.0)
        if reads["normal"]:
            set_uniform(program, "material_normal_scale", material.normal_scale if pbr else 1.0)
        mirrored = uv_sets = 0
        uv_matrices = np.tile(np.eye(3), (len(TEXTURE_SLOTS), 1, 1))
        for k, slot in enumerate(TEXTURE_SLOTS):
            if not reads[slot]:
                continue  # this variant reads white there without a lookup
            texture = textures[slot]
            mirrored |= sum(1 << (2 * k + axis) for axis in (0, 1) if texture.wrap[axis] == "mirrored_repeat")
            uv_matrices[k] = texture.uv_matrix()
            uv_sets |= texture.uv_set << k
            unit = slot_unit(slot)
            self._upload(texture, slot_is_srgb(material, slot)).use(unit)
            set_uniform(program, f"material_{slot}_texture", unit)
        set_uniform(program, "material_mirrored", mirrored)
        set_uniform(program, "material_uv_sets", uv_sets)
        # GLSL's mat3 is column-major: each matrix written transposed. The compiler may
        # shorten the array to the slots the variant reads, from slot 0 on.
        transforms = program["material_uv_transform"]
        columns = uv_matrices[:transforms.array_length].transpose(0, 2, 1)
        transforms.write(np.ascontiguousarray(columns, "f4").tobytes())

    def release(self) -> None:
        for texture in {*self._textures.values()}:
            texture.release()
        self._textures.clear()
