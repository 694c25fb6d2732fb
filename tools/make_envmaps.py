"""Generate the procedural environment maps assets/env/overcast.exr and clear_sky.exr.

    python tools/make_envmaps.py [--out assets/env]

Deterministic (no random numbers): running it again rewrites the same files.

Texel placement follows the lookup of fsgl.envmap (the same as Mitsuba's envmap):
column c sits at u = (c + ½)/W, row r at v = r/(H − 1), so row 0 is exactly the zenith
and the last row exactly the nadir. Each texel holds the analytic radiance in its
direction; only the sun, which is a few texels wide, is averaged over the texel's
footprint so that its soft edge does not alias.

- overcast.exr: the CIE standard overcast sky, L(θ) = Lz·(1 + 2 cos θ)/3 (zenith three
  times as bright as the horizon), over a darker brownish-green ground; the horizon is
  blended over ±3° so the map has no sharp feature.
- clear_sky.exr: the CIE standard clear sky (ISO 15469 type 12) luminance distribution,
  coloured from deep blue at the zenith to whitish near the horizon and the sun, over a
  darker ground, plus a sun disk of angular radius 1° (about twice the real sun, so that
  it covers a few texels) whose edge falls off linearly from 0.85° to 1.15°. The sun is
  at elevation 40°, coming from the viewer's front left for the default camera (world
  direction ≈ (−0.66, 0.64, 0.38)). Its radiance is set so that the sun's irradiance at
  normal incidence is SUN_TO_SKY times the sky's irradiance on a horizontal plane, as
  on a clear day, which makes the shadows distinct.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Callable

import numpy as np
import OpenImageIO as oiio

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

from fsgl.envmap import EnvironmentMap, luminance  # noqa: E402
from fsgl.scene import Environment  # noqa: E402

WIDTH, HEIGHT = 1024, 512
HALF_MAX = 65504.0
FIXED_DATE_TIME = "2024:01:01 00:00:00"

# Overcast sky
OVERCAST_ZENITH = 1.2            # zenith luminance; the horizon is a third of it
OVERCAST_GROUND = (0.22, 0.20, 0.15)  # rgb radiance of the ground (luminance ≈ 0.2)
OVERCAST_BLEND_DEG = 3.0

# Clear sky (CIE standard clear sky, ISO 15469:2004 type 12)
CIE_CLEAR = dict(a=-1.0, b=-0.32, c=10.0, d=-3.0, e=0.45)
CLEAR_ZENITH = 0.5               # zenith luminance
SKY_ZENITH_RGB = (0.20, 0.38, 1.00)
SKY_HAZE_RGB = (0.95, 0.97, 1.00)
CLEAR_GROUND = (0.12, 0.10, 0.08)  # rgb radiance of the ground (luminance ≈ 0.1)
CLEAR_BLEND_DEG = 0.5            # the horizon is nearly sharp; just avoid aliasing
SUN_ELEVATION_DEG = 40.0
SUN_AZIMUTH_DEG = 240.0          # φ of docs/conventions.md (u = φ/360°): 240° is towards (−x, +z)
SUN_RADIUS_DEG = 1.0             # angular radius at half radiance
SUN_EDGE_DEG = 0.15              # half-width of the linear fall-off at the edge
SUN_RGB = (1.0, 0.93, 0.82)      # warm white (scaled to the sun luminance below)
SUN_TO_SKY = 6.0                 # sun normal irradiance / sky horizontal irradiance
SUN_SUPERSAMPLE = 8              # per texel side, for texels near the sun
MIN_CLEAR_SKY_RANGE = 1e4        # sun / darkest texel: the map must be a hard case


def texel_directions(width: int = WIDTH, height: int = HEIGHT) -> np.ndarray:
    """(H, W, 3) unit directions of the texel positions (module docstring)."""
    u = (np.arange(width) + 0.5) / width
    v = np.arange(height) / (height - 1)
    return uv_to_direction(u[None, :], v[:, None])


def uv_to_direction(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """docs/conventions.md section 3: φ = 2πu, θ = πv, d = (sin φ sin θ, cos θ, −cos φ sin θ)."""
    phi, theta = 2 * np.pi * np.asarray(u), np.pi * np.asarray(v)
    phi, theta = np.broadcast_arrays(phi, theta)
    return np.stack([np.sin(phi) * np.sin(theta), np.cos(theta), -np.cos(phi) * np.sin(theta)],
                    axis=-1)


def smoothstep(edge0: float, edge1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - edge0) / (edge1 - edge0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def with_luminance(rgb: tuple[float, float, float] | np.ndarray, lum: np.ndarray) -> np.ndarray:
    """Colour ``rgb`` (..., 3) rescaled to luminance ``lum`` (...)."""
    rgb = np.asarray(rgb, dtype=np.float64)
    return rgb / luminance(rgb)[..., None].astype(np.float64) * np.asarray(lum)[..., None]


def over_ground(sky: np.ndarray, ground: tuple[float, float, float], d: np.ndarray,
                blend_deg: float) -> np.ndarray:
    """Blend sky radiance into a constant ground across the horizon (±blend_deg)."""
    elevation = np.degrees(np.arcsin(np.clip(d[..., 1], -1, 1)))
    t = smoothstep(-blend_deg, blend_deg, elevation)[..., None]
    return sky * t + np.asarray(ground) * (1 - t)


# -- overcast --------------------------------------------------------------------------------
def overcast(d: np.ndarray) -> np.ndarray:
    cos_theta = np.clip(d[..., 1], 0.0, 1.0)  # the sky below the horizon is never shown
    sky_lum = OVERCAST_ZENITH * (1 + 2 * cos_theta) / 3
    sky = with_luminance((0.92, 0.96, 1.0), sky_lum)  # a faint blue-grey
    return over_ground(sky, OVERCAST_GROUND, d, OVERCAST_BLEND_DEG)


# -- clear sky -------------------------------------------------------------------------------
def sun_direction() -> np.ndarray:
    el, az = math.radians(SUN_ELEVATION_DEG), math.radians(SUN_AZIMUTH_DEG)
    return uv_to_direction(az / (2 * math.pi), (math.pi / 2 - el) / math.pi)


def cie_clear_relative(d: np.ndarray, sun: np.ndarray) -> np.ndarray:
    """CIE clear-sky luminance relative to the zenith's: f(γ)φ(θ) / (f(θs)φ(0))."""
    k = CIE_CLEAR
    cos_theta = np.clip(d[..., 1], 0.02, 1.0)  # φ(θ) diverges at the horizon; stay above it
    gamma = np.arccos(np.clip(d @ sun, -1, 1))
    theta_sun = math.acos(float(sun[1]))

    def f(g: np.ndarray | float) -> np.ndarray:
        return 1 + k["c"] * (np.exp(k["d"] * g) - math.exp(k["d"] * math.pi / 2)) \
            + k["e"] * np.cos(g) ** 2

    def phi(ct: np.ndarray | float) -> np.ndarray:
        return 1 + k["a"] * np.exp(k["b"] / ct)

    return f(gamma) * phi(cos_theta) / (f(theta_sun) * phi(1.0))


def clear_sky_without_sun(d: np.ndarray, sun: np.ndarray) -> np.ndarray:
    lum = CLEAR_ZENITH * cie_clear_relative(d, sun)
    elevation = np.arcsin(np.clip(d[..., 1], 0, 1))
    gamma = np.arccos(np.clip(d @ sun, -1, 1))
    # Whiter towards the horizon (haze) and around the sun (forward scattering).
    haze = 1 - (1 - 0.8 * np.exp(-elevation / 0.15)) * (1 - 0.7 * np.exp(-gamma / 0.3))
    rgb = np.asarray(SKY_ZENITH_RGB) * (1 - haze[..., None]) + np.asarray(SKY_HAZE_RGB) * haze[..., None]
    return over_ground(with_luminance(rgb, lum), CLEAR_GROUND, d, CLEAR_BLEND_DEG)


def sun_profile(d: np.ndarray, sun: np.ndarray) -> np.ndarray:
    """Sun coverage in [0, 1]: 1 inside, linear fall-off across the edge."""
    gamma = np.degrees(np.arccos(np.clip(d @ sun, -1, 1)))
    return np.clip((SUN_RADIUS_DEG + SUN_EDGE_DEG - gamma) / (2 * SUN_EDGE_DEG), 0.0, 1.0)


def sun_coverage(width: int, height: int, sun: np.ndarray) -> np.ndarray:
    """(H, W) sun profile averaged over each texel's footprint (only near the sun)."""
    cover = np.zeros((height, width))
    d = texel_directions(width, height)
    near = np.degrees(np.arccos(np.clip(d @ sun, -1, 1))) < SUN_RADIUS_DEG + SUN_EDGE_DEG + 2.0
    rows, cols = np.nonzero(near)
    offsets = (np.arange(SUN_SUPERSAMPLE) + 0.5) / SUN_SUPERSAMPLE - 0.5  # within ±½ texel
    du = (cols[:, None, None] + 0.5 + offsets[None, None, :]) / width
    dv = (rows[:, None, None] + offsets[None, :, None]) / (height - 1)
    cover[rows, cols] = sun_profile(uv_to_direction(du, np.clip(dv, 0, 1)), sun).mean(axis=(1, 2))
    return cover


def horizontal_irradiance(radiance: np.ndarray) -> float:
    """∫ L(ω) max(0, cos θ) dω over the map, with texel solid angles from the rows' spacing."""
    height, width = radiance.shape[:2]
    theta = np.arange(height) / (height - 1) * np.pi
    d_omega = (2 * np.pi / width) * (np.pi / (height - 1)) * np.sin(theta)
    weight = d_omega * np.clip(np.cos(theta), 0, None)
    return float((luminance(radiance).astype(np.float64) * weight[:, None]).sum())


def clear_sky(width: int = WIDTH, height: int = HEIGHT) -> np.ndarray:
    sun = sun_direction()
    sky = clear_sky_without_sun(texel_directions(width, height), sun)
    sun_solid_angle = 2 * np.pi * (1 - math.cos(math.radians(SUN_RADIUS_DEG)))
    sun_lum = SUN_TO_SKY * horizontal_irradiance(sky) / sun_solid_angle
    cover = sun_coverage(width, height, sun)[..., None]
    return sky * (1 - cover) + with_luminance(SUN_RGB, np.asarray(sun_lum)) * cover


# -- output ----------------------------------------------------------------------------------
def write_exr(path: Path, rgb: np.ndarray) -> None:
    """Half-float RGB EXR with zip compression (the values are checked to fit)."""
    if rgb.max() >= HALF_MAX or rgb.min() < 0 or not np.isfinite(rgb).all():
        raise SystemExit(f"{path}: values do not fit half floats ({rgb.min()}..{rgb.max()})")
    spec = oiio.ImageSpec(rgb.shape[1], rgb.shape[0], 3, oiio.HALF)
    spec.attribute("compression", "zip")
    spec.attribute("DateTime", FIXED_DATE_TIME)  # else OIIO stamps the time: files would differ
    out = oiio.ImageOutput.create(str(path))
    if out is None or not out.open(str(path), spec) or not out.write_image(rgb.astype(np.float32)):
        raise SystemExit(f"cannot write {path}: {oiio.geterror()}")
    out.close()


def report(path: Path) -> float:
    """Print and return the dynamic range as fsgl sees the written file."""
    lum = luminance(EnvironmentMap.load(Environment(path=path)).radiance)
    dynamic_range = float(lum.max() / lum.min())
    print(f"{path}: {WIDTH}x{HEIGHT}, luminance {lum.min():.4g} .. {lum.max():.4g}, "
          f"dynamic range {dynamic_range:.3g}")
    return dynamic_range


MAPS: dict[str, Callable[[], np.ndarray]] = {
    "overcast.exr": lambda: overcast(texel_directions()),
    "clear_sky.exr": clear_sky,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "assets" / "env")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name, make in MAPS.items():
        write_exr(args.out / name, make().astype(np.float32))
        dynamic_range = report(args.out / name)
        if name == "clear_sky.exr" and dynamic_range < MIN_CLEAR_SKY_RANGE:
            raise SystemExit(f"{name}: dynamic range {dynamic_range:.3g} < {MIN_CLEAR_SKY_RANGE:g}")


if __name__ == "__main__":
    main()
