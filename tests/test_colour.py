"""Maps with other primaries than Rec.709 (fsgl/colour.py): read as Mitsuba 3 reads them,
Rec.709 files untouched to the bit, malformed chromaticities one-line errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fsgl import colour, envmap
from fsgl.envmap import read_radiance
from fsgl.errors import FsglError
from fsgl.image_io import ImageReader

from test_cli import SMALL, run_cli
from test_robustness import load_map, one_line, write_oiio

# ACEScg: the AP1 primaries and the ACES white (about D60).
AP1 = (0.713, 0.293, 0.165, 0.830, 0.128, 0.044, 0.32168, 0.33767)


def acescg_map() -> np.ndarray:
    """16 x 32: eight columns of four texels, each a saturated AP1 colour (red, green, blue,
    yellow, cyan, magenta, white, orange), brighter row by row."""
    colours = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, 1, 1], [1, 0, 1], [1, 1, 1],
                        [0.8, 0.5, 0.3]], np.float32)
    brightness = np.geomspace(0.05, 20.0, 16, dtype=np.float32)[:, None, None]
    return (brightness * np.repeat(colours, 4, axis=0)[None]).astype(np.float32)


def test_acescg_map_is_read_as_mitsuba_reads_it(tmp_path):
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    raw = acescg_map()
    path = write_oiio(tmp_path / "acescg.exr", raw, chromaticities=AP1)
    with ImageReader(path) as image:  # the attribute survives the round trip
        np.testing.assert_array_equal(image.chromaticities, np.float32(AP1))
    # As Mitsuba's envmap emitter reads its file: a Bitmap, converted to linear float32 RGB.
    bitmap = mi.Bitmap(str(path)).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False)
    mitsuba = np.array(bitmap)
    assert np.abs(mitsuba - raw).max() > 0.1 * raw.max()  # Mitsuba does convert
    assert mitsuba.min() < 0  # AP1's saturated colours lie outside Rec.709
    with pytest.warns(UserWarning, match="texels are negative; clamped to 0"):
        ours = load_map(path)
    # fsgl clamps what lies outside Rec.709 to 0, as it clamps negative file texels.
    np.testing.assert_allclose(ours, np.maximum(mitsuba, 0), rtol=1e-4, atol=1e-6 * float(mitsuba.max()))


def test_conversion_band_by_band_equals_the_whole_map(tmp_path, monkeypatch):
    path = write_oiio(tmp_path / "acescg.exr", acescg_map(), chromaticities=AP1)
    with pytest.warns(UserWarning):
        whole = read_radiance(path)
    monkeypatch.setattr(envmap, "BAND_TEXELS", 3 * 32)  # bands of three rows
    monkeypatch.setattr(colour, "CONVERT_TEXELS", 40)
    with pytest.warns(UserWarning):
        banded = read_radiance(path)
    np.testing.assert_array_equal(banded, whole)


@pytest.mark.parametrize("offset", [0.0, 2e-4])  # Rec.709 to float32, and within Mitsuba's tolerance
def test_rec709_attribute_changes_no_bit(tmp_path, offset):
    rng = np.random.default_rng(3)
    pixels = rng.uniform(0.0, 5.0, (8, 16, 3)).astype(np.float32)
    plain = load_map(write_oiio(tmp_path / "plain.exr", pixels))
    rec709 = tuple(c + offset for c in colour.REC709)
    tagged = load_map(write_oiio(tmp_path / "rec709.exr", pixels, chromaticities=rec709))
    assert tagged.tobytes() == plain.tobytes() == pixels.tobytes()


@pytest.mark.parametrize("chromaticities, message", [
    (AP1[:7], "must be 8 finite numbers"),
    (AP1 + (0.3,), "must be 8 finite numbers"),
    (AP1[:6] + (math.nan, 0.33), "must be 8 finite numbers"),
    (AP1[:2] + (math.inf,) + AP1[3:], "must be 8 finite numbers"),
    ((0.1, 0.1, 0.2, 0.2, 0.3, 0.3, 0.3127, 0.329), "collinear primaries"),
    ((0.64, 0.33, 0.64, 0.33, 0.15, 0.06, 0.3127, 0.329), "collinear primaries"),
    (AP1[:6] + (0.32, 0.0), "white point with y = 0"),
])
def test_bad_chromaticities_are_one_line_errors(tmp_path, chromaticities, message):
    path = write_oiio(tmp_path / "bad.exr", np.ones((2, 4, 3), np.float32), chromaticities=chromaticities)
    with pytest.raises(FsglError, match=message) as error:
        load_map(path)
    one_line(str(error.value))
    assert str(path) in str(error.value)


@pytest.mark.parametrize("value", ["0.7 0.3 0.2 0.8 0.1 0.05 0.32 0.34", ("a",) * 8, (True,) * 8, 0.5,
                                   "x\n" * 100])
def test_attributes_that_are_not_numbers_are_one_line_errors(value):
    with pytest.raises(FsglError, match="must be 8 finite numbers") as error:
        colour.to_rec709(value, "map.exr")
    one_line(str(error.value))
    assert len(str(error.value)) < 200


def test_cli_refuses_a_bad_chromaticities_map_in_one_line(tmp_path):
    bad = write_oiio(tmp_path / "bad.exr", np.ones((2, 4, 3), np.float32), chromaticities=AP1[:7])
    result = run_cli("render", "--env", str(bad), *SMALL, "--out", str(tmp_path / "x.exr"), cwd=tmp_path)
    assert result.returncode != 0
    assert result.stderr.count("\n") == 1 and result.stderr.startswith("fsgl: ")
    assert "chromaticities" in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "x.exr").exists()


def radiance_file(path: Path, primaries: str | None) -> Path:
    """A 4 x 2 Radiance file written by hand (flat RGBE texels), with a PRIMARIES= line or without."""
    header = "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n" + (f"PRIMARIES={primaries}\n" if primaries else "")
    texels = bytes(b for i in range(8) for b in (128 + 8 * i, 64, 200 - 10 * i, 129))
    path.write_bytes((header + "\n-Y 2 +X 4\n").encode() + texels)
    return path


def test_radiance_primaries_are_not_converted_as_in_mitsuba(tmp_path):
    """OpenImageIO (3.2) reports no PRIMARIES= of a Radiance file, and Mitsuba 3's RGBE reader
    skips the line: the file reads as Rec.709, as the same file without the line. Should
    OpenImageIO start to report it as chromaticities, this test fails and says so."""
    primaries = " ".join(f"{c:g}" for c in AP1)
    tagged = radiance_file(tmp_path / "ap1.hdr", primaries)
    plain = radiance_file(tmp_path / "plain.hdr", None)
    with ImageReader(tagged) as image:
        assert image.chromaticities is None
    np.testing.assert_array_equal(load_map(tagged), load_map(plain))
    assert load_map(plain).max() > 0
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    np.testing.assert_array_equal(np.array(mi.Bitmap(str(tagged))), np.array(mi.Bitmap(str(plain))))
