"""Numbers that Python and GLSL must agree on bit for bit, written once: here.

The numpy twins import them (fsgl/sampling/random.py, fsgl/sampling/shading.py, ...), and
ShaderLoader (fsgl/gl/shaders.py) hands every program the same names as #defines
(``GLSL_DEFINES``), as it does fsgl/gl/bindings.py's binding numbers, so that no GLSL file
writes them (tests/test_shared_constants.py): ``seed_for(pixel, seed, STREAM_ENV)``.
``UINTS`` become ``uint`` literals (``747796405u``), ``FLOATS`` float literals.
"""

from __future__ import annotations

# -- PCG (Jarzynski & Olano 2020; fsgl/sampling/random.py, glsl/common/random.glsl) ----------
PCG_MULTIPLIER = 747796405          # the LCG step: state * PCG_MULTIPLIER + PCG_INCREMENT
PCG_INCREMENT = 2891336453
PCG_OUTPUT_MULTIPLIER = 277803737   # the RXS-M-XS output permutation
PCG4D_MULTIPLIER = 1664525          # pcg4d's LCG step
PCG4D_INCREMENT = 1013904223

# -- random streams for seed_for: one per consumer, so their random numbers are independent --
STREAM_BRDF = 0
STREAM_DITHER = 1
STREAM_RESAMPLE = 2
STREAM_ENV = 3
STREAM_MIS_BRDF = 4
STREAM_MIS_ENV = 5
STREAM_REFERENCE = 6
STREAM_FS_MIS_GRID = 7
STREAM_FS_MIS_ENV = 8
STREAM_FS_PRODUCT = 9
STREAM_SHADOW_RAYS = 10  # the per-query variation of a visibility mode (the cube march's jitter)
STREAM_FS_PRODUCT_LIGHTS = 11  # fs-product's light-block samples on a glossy pixel
STREAM_COVERAGE = 12     # the G-buffer's "blend" decisions (glsl/gbuffer/coverage.glsl)
STREAM_EMITTERS = 13     # the points sampled on emissive surfaces (glsl/lighting/emitters.glsl)

# -- sequences ---------------------------------------------------------------------------------
GOLDEN_RATIO_32 = 0x9E3779B9        # 2^32 / phi: a new seed per pass (glsl/lighting/pixel_sampling.glsl)
R2_STEP_X = 3242174889              # Roberts' R2 sequence in 0.32 fixed point
R2_STEP_Y = 2447445413              # (fsgl/sampling/reference.py, glsl/sampling/reference.glsl)

# -- float32 scales and clamps -------------------------------------------------------------------
INV_2_24 = 1.0 / 16777216.0         # 2^-24: the top 24 bits of a word as a float in [0, 1), exact
INV_2_32 = 2.0 ** -32               # 2^-32: a 0.32 fixed-point word (a bit-reversed index) as a float
BELOW_ONE = 0.99999994              # the largest float32 below 1: where [0, 1) clamps
SHADING_NORMAL_MIN_COS = 1e-3       # the least cosine of a shading normal with n_g (fsgl/shading_normal.py)
VIEW_MIN_COS = 1e-3                 # the least cosine of the view direction with n_s (fsgl/materials/bsdf.py)
GGX_ALPHA_MIN = 1e-3                # the least GGX alpha (fsgl/materials/material.py)
DIELECTRIC_F0 = 0.04                # glTF's dielectric Fresnel at normal incidence (ior 1.5)

# -- colour -----------------------------------------------------------------------------------------
LUMINANCE_R = 0.2126                # Rec.709 luminance weights (docs/conventions.md section 2):
LUMINANCE_G = 0.7152                # fsgl.envmap.luminance, glsl/common/constants.glsl's luminance()
LUMINANCE_B = 0.0722

# -- fs-mis's grid (fsgl/sampling/fs_mis.py, glsl/sampling/fs_mis_estimator.glsl) ----------------
FS_MIS_SCAN_CELL = 4                # a scan cell is this many cells of the paper's grid a side
FS_MIS_CLAMP = 4.0                  # a cell's importance is at most this many times the mean
FS_MIS_GLOSSY_FLOOR = 0.5           # a glossy pixel's cells get this many times the mean on top

# -- fs-product's light blocks (fsgl/product_tables.py) -----------------------------------------
PRODUCT_LIGHT_BLOCKS = 48           # the map's most probable blocks, weighted per glossy pixel by its lobe
# A glossy pixel keeps the product's samples where its lobe is broad and weak: GGX alpha >= the
# first, specular share 1 - p_d times G1(cos_o)^2 <= the second times alpha^2 cos_o^2 (fsgl.sampling.fs_product.takes_product;
# tools/bench_broad_lobes.py measured them).
PRODUCT_GLOSSY_MIN_ALPHA = 0.17
PRODUCT_GLOSSY_MAX_PEAK = 8.0

# -- material kinds, the G-buffer's codes (fsgl/materials/material.py) ---------------------------
MATERIAL_DIFFUSE = 0
MATERIAL_CONDUCTOR = 1
MATERIAL_PBR = 2
MATERIAL_SPECULAR_GLOSSINESS = 3

# -- the sampling tables' guides (fsgl/cdf_guide.py) -----------------------------------------------
CDF_GUIDE_CELLS = 256  # a CDF's guide table has this many cells, plus one entry (fsgl/cdf_guide.py)
BLOCK_GUIDE_CELLS = 16  # the same for the searches inside one of fs-product's blocks (its rows, columns)

# -- alpha modes, the coverage tests' codes (fsgl.materials.ALPHA_MODES, in that order) -----------
ALPHA_OPAQUE = 0
ALPHA_MASK = 1
ALPHA_BLEND = 2

_TABLE = dict(globals())
UINTS: dict[str, int] = {name: value for name, value in _TABLE.items()
                         if name.isupper() and isinstance(value, int)}
FLOATS: dict[str, float] = {name: value for name, value in _TABLE.items()
                            if name.isupper() and isinstance(value, float)}

# What ShaderLoader defines in every program: uint literals carry their "u".
GLSL_DEFINES: dict[str, str | float] = {**{name: f"{value}u" for name, value in UINTS.items()}, **FLOATS}
