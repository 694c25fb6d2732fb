"""Every storage-buffer binding and texture unit that fsgl's programs use, in one table.

Python binds by these names (``buffer.bind_to_storage_buffer(BINDING_LIGHTS)``,
``texture.use(UNIT_CUBE_ATLAS)``), and ShaderLoader (fsgl/gl/shaders.py) hands every
program it builds the same names as #defines (``GLSL_DEFINES``), so that no GLSL file
writes a number: ``layout(std430, binding = BINDING_LIGHTS)``.

A number names one thing: no two storage buffers share a binding and no two textures
share a unit, not even those of programs that never run together (tests/test_bindings.py),
so a glance at this table tells what a binding point holds. Test and tool kernels take
theirs from ``BINDING_FREE`` on: ``BINDING_FREE_0``, ``BINDING_FREE_1``, ... in GLSL
(GLSL 4.30 takes no arithmetic in a layout), ``BINDING_FREE + k`` in Python.
"""

from __future__ import annotations

# -- storage buffers: layout(std430, binding = BINDING_<NAME>) --------------------------------
BINDING_FACE_NORMALS = 5         # glsl/gbuffer/gbuffer.frag (fsgl/passes/gbuffer.py)
BINDING_VOXEL_BITS = 6           # glsl/visibility/voxel_grid.glsl (fsgl/visibility/voxel.py)
BINDING_CUBE_OBJECTS = 7         # glsl/visibility/cube.glsl (fsgl/visibility/cube.py)
BINDING_VOXELIZE_TRIANGLES = 8   # glsl/visibility/voxel/voxelize.comp
BINDING_VOXELIZE_JOBS = 9        # glsl/visibility/voxel/voxelize.comp
BINDING_LIGHTS = 10              # glsl/lighting/punctual.glsl (fsgl/lights.py)
BINDING_ALPHA_TRIANGLES = 11     # glsl/visibility/bvh.glsl: cut-out triangles (fsgl/visibility/bvh_alpha.py)
BINDING_ALPHA_MATERIALS = 12     # glsl/visibility/bvh.glsl: their materials
BINDING_EMITTER_TRIANGLES = 13   # glsl/lighting/emitters.glsl: emissive triangles (fsgl/emitters.py)
BINDING_EMITTER_MATERIALS = 14   # glsl/lighting/emitters.glsl: their materials
BINDING_FACE_OFFSETS = 15        # glsl/gbuffer/gbuffer.frag: shadow-ray offsets (fsgl/geometry.py)

# -- texture units: the value of a sampler2D uniform ------------------------------------------
UNIT_GBUFFER_POSITION = 0        # glsl/lighting/surface.glsl: gbuffer_<target>, in the order
UNIT_GBUFFER_NORMAL = 1          # of fsgl/passes/gbuffer.py's TARGETS
UNIT_GBUFFER_ALBEDO = 2
UNIT_GBUFFER_GEOMETRIC = 3
UNIT_GBUFFER_MATERIAL = 12
UNIT_GBUFFER_EMISSION = 13
UNIT_ENV_TEXELS = 4              # glsl/common/envmap.glsl: env_texels
UNIT_CUBE_ATLAS = 5              # glsl/visibility/cube.glsl: cube_atlas
UNIT_CUBE_LAYER0 = 6             # glsl/visibility/cube/: layer k of the atlas build at
UNIT_CUBE_LAYER1 = 7             # UNIT_CUBE_LAYER0 + k, read by the next layer's peel
UNIT_CUBE_LAYER2 = 8             # (face.frag: previous_layer) and by pack.frag (layer<k>)
UNIT_CUBE_LAYER3 = 9
UNIT_ENV_IMPORTANCE = 10          # glsl/common/envmap.glsl: env_importance
UNIT_EDGE_MASK = 11               # glsl/lighting/lighting.frag: edge_mask (fsgl/edges.py)
UNIT_TEXTURE_COLOR = 14           # glsl/gbuffer/material.glsl: material_<slot>, the textures
UNIT_TEXTURE_METALLIC_ROUGHNESS = 15  # of the object being drawn (fsgl.materials.TEXTURE_SLOTS)
UNIT_TEXTURE_NORMAL = 16
UNIT_TEXTURE_EMISSION = 17
UNIT_BVH_NODES = 18               # glsl/visibility/bvh.glsl: the BVH (fsgl/visibility/bvh.py)
UNIT_BVH_TRIANGLES = 19
UNIT_ALPHA_ATLAS = 20             # glsl/visibility/bvh.glsl: cut-out materials' alpha (fsgl/visibility/bvh_alpha.py)
UNIT_EMITTER_ATLAS = 21           # glsl/lighting/emitters.glsl: emission textures (fsgl/emitters.py)
UNIT_GBUFFER_SPECULAR = 22        # glsl/lighting/surface.glsl: gbuffer_specular (after the others were taken)
UNIT_ENV_MARGINAL = 23            # glsl/lighting/env_sampling.glsl: the sampling tables (fsgl/passes/lighting.py)
UNIT_ENV_CONDITIONAL = 24
UNIT_ENV_PRODUCT = 25             # glsl/sampling/fs_product.glsl (fsgl/product_tables.py)
UNIT_ENV_GUIDES = 26              # glsl/lighting/env_sampling.glsl: the tables' guides (fsgl/cdf_guide.py)

# -- the rest, for test and tool kernels (tests/glsl/) ------------------------------------------
BINDING_FREE = 16                # the first storage binding that fsgl itself leaves free
FREE_BINDINGS = 8                # BINDING_FREE_0 .. BINDING_FREE_7 in GLSL

_TABLE = dict(globals())
STORAGE_BUFFERS: dict[str, int] = {name: number for name, number in _TABLE.items()
                                   if name.startswith("BINDING_") and name != "BINDING_FREE"}
TEXTURE_UNITS: dict[str, int] = {name: number for name, number in _TABLE.items() if name.startswith("UNIT_")}
CUBE_LAYER_UNITS = (UNIT_CUBE_LAYER0, UNIT_CUBE_LAYER1, UNIT_CUBE_LAYER2, UNIT_CUBE_LAYER3)

# What ShaderLoader defines in every program, after the caller's own defines.
GLSL_DEFINES: dict[str, int] = {**STORAGE_BUFFERS, **TEXTURE_UNITS, "BINDING_FREE": BINDING_FREE,
                                **{f"BINDING_FREE_{k}": BINDING_FREE + k for k in range(FREE_BINDINGS)}}
