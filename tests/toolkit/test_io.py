"""Tests for indoortopo.io: reading floorplans, atomic writers, memory check.

Every fixture is a tiny raster or text file made in ``tmp_path`` with an
expectation computed by hand in the test.
"""

import doctest
import json
import math
import os
import warnings
from pathlib import Path

import geopandas as gpd
import numpy as np
import pytest
import rasterio
import shapely.geometry as sg
from affine import Affine
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from rasterio.crs import CRS
from rasterio.enums import ColorInterp
from rasterio.errors import NotGeoreferencedWarning

import indoortopo.io as tio
from indoortopo.errors import (
    ArgumentError,
    BandError,
    FloorplanError,
    FormatError,
    IndoorTopoError,
    InputFileError,
    MemoryLimitError,
    OutputPathError,
    OutputWriteError,
)
from indoortopo.io import (
    Floorplan,
    check_output_path,
    floorplan_from_array,
    memory_check,
    read_floorplan,
    vector_driver,
    write_json,
    write_layers,
    write_png,
    write_raster,
    write_text,
)

SHARED_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"

# A plan with a blocked border and a free interior, as grey values.
PLAN = np.array(
    [
        [0, 0, 0, 0, 0],
        [0, 255, 255, 251, 0],
        [0, 250, 249, 255, 0],
        [0, 0, 0, 0, 0],
    ],
    dtype=np.uint8,
)
PLAN_FREE = PLAN >= 250


def write_test_raster(path, bands, *, driver="GTiff", crs=None, transform=None, nodata=None,
                      colormap=None, colorinterp=None, **options):
    """Write (bands, rows, cols) or (rows, cols) data with rasterio."""
    bands = np.asarray(bands)
    if bands.ndim == 2:
        bands = bands[np.newaxis]
    profile = dict(driver=driver, width=bands.shape[2], height=bands.shape[1],
                   count=bands.shape[0], dtype=bands.dtype.name, **options)
    if crs is not None:
        profile["crs"] = crs
    if transform is not None:
        profile["transform"] = transform
    if nodata is not None:
        profile["nodata"] = nodata
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotGeoreferencedWarning)
        with rasterio.open(path, "w", **profile) as ds:
            ds.write(bands)
            if colormap is not None:
                ds.write_colormap(1, colormap)
            if colorinterp is not None:
                ds.colorinterp = colorinterp
    return Path(path)


def listing(folder):
    """All names in a folder, hidden ones included."""
    return sorted(os.listdir(folder))


def list_layers(path):
    try:
        import pyogrio
    except ImportError:
        import fiona

        return sorted(fiona.listlayers(path))
    return sorted(str(name) for name, _ in pyogrio.list_layers(path))


def test_module_doctests():
    import importlib
    import pkgutil

    attempted = 0
    for info in pkgutil.iter_modules(tio.__path__):
        result = doctest.testmod(importlib.import_module(f"indoortopo.io.{info.name}"))
        assert result.failed == 0, info.name
        attempted += result.attempted
    assert attempted >= 4


def test_io_does_not_import_numba():
    # In a fresh interpreter: io must work on a stack without numba.
    import subprocess
    import sys

    toolkit = str(Path(tio.__file__).resolve().parents[2])
    code = "import sys, indoortopo.io; print('numba' in sys.modules)"
    env = dict(os.environ, PYTHONPATH=toolkit)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# ---------------------------------------------------------------------------
# Floorplan and floorplan_from_array
# ---------------------------------------------------------------------------


def test_floorplan_properties_rotated_transform():
    # 30 degree rotation, 2 m pixels: column and row vectors both have length 2.
    cos, sin = math.cos(math.radians(30)), math.sin(math.radians(30))
    t = Affine(2 * cos, -2 * sin, 10, 2 * sin, 2 * cos, 20)
    fp = Floorplan(np.array([[True, False], [True, True]]), t, None, "x")
    assert fp.shape == (2, 2)
    assert fp.pixel_size == pytest.approx((2.0, 2.0))
    assert fp.free_area == pytest.approx(3 * 4.0)
    assert fp.georeferenced
    assert "shape=(2, 2)" in repr(fp)


def test_floorplan_identity_is_not_georeferenced():
    fp = Floorplan(np.ones((2, 2), bool), Affine.identity(), None, "x")
    assert not fp.georeferenced
    assert fp.pixel_size == (1.0, 1.0)
    assert fp.free_area == 4.0


def test_floorplan_rejects_non_bool_and_makes_contiguous():
    with pytest.raises(FloorplanError, match="2-D bool array"):
        Floorplan(np.ones((2, 2), np.uint8), Affine.identity(), None, "x")
    with pytest.raises(ArgumentError, match="affine.Affine"):
        Floorplan(np.ones((2, 2), bool), (1, 0, 0, 0, 1, 0), None, "x")
    base = np.zeros((3, 4), bool)
    base[1, 1:3] = True
    fp = Floorplan(base.T, Affine.identity(), None, "x")
    assert fp.free.flags.c_contiguous
    np.testing.assert_array_equal(fp.free, base.T)


def test_from_array_uint8_default_threshold_and_pixel_size():
    fp = floorplan_from_array(PLAN, pixel_size=0.5, source="demo")
    np.testing.assert_array_equal(fp.free, PLAN_FREE)
    assert fp.free.dtype == np.bool_ and fp.free.flags.c_contiguous
    # Origin at the lower-left corner, y up.
    assert tuple(fp.transform)[:6] == (0.5, 0.0, 0.0, 0.0, -0.5, 2.0)
    assert fp.crs is None
    assert fp.source == "demo"
    assert fp.free_area == pytest.approx(5 * 0.25)


def test_from_array_bool_01_threshold_invert():
    mask = np.array([[True, False], [False, False]])
    np.testing.assert_array_equal(floorplan_from_array(mask).free, mask)
    ints = mask.astype(np.int64)
    np.testing.assert_array_equal(floorplan_from_array(ints).free, mask)
    np.testing.assert_array_equal(floorplan_from_array(mask, invert=True).free, ~mask)
    ramp = np.array([[10, 100], [200, 0]], np.int32)
    np.testing.assert_array_equal(
        floorplan_from_array(ramp, free_threshold=100).free, [[False, True], [True, False]]
    )
    with pytest.raises(FloorplanError, match="no default threshold.*free_threshold="):
        floorplan_from_array(ramp)
    with pytest.raises(FloorplanError, match="floating-point.*free_threshold="):
        floorplan_from_array(ramp.astype(np.float32))


def test_from_array_all_free_is_accepted_but_none_free_is_not():
    fp = floorplan_from_array(np.ones((3, 3), bool))
    assert fp.free.all()
    with pytest.raises(FloorplanError, match="no free pixel with free_threshold=250.*invert=True"):
        floorplan_from_array(np.full((3, 3), 100, np.uint8))


def test_from_array_channels_last_rgba():
    rgba = np.zeros((1, 4, 4), np.uint8)
    rgba[0, 0] = (255, 255, 255, 255)  # white, opaque: free
    rgba[0, 1] = (255, 255, 255, 0)  # white, transparent: blocked
    rgba[0, 2] = (255, 255, 240, 10)  # luma 253: free
    rgba[0, 3] = (250, 250, 200, 255)  # luma 244: blocked
    fp = floorplan_from_array(rgba)
    np.testing.assert_array_equal(fp.free, [[True, False, True, False]])


def test_from_array_crs_and_transform_arguments():
    fp = floorplan_from_array(PLAN, crs="EPSG:25832", transform=Affine(1, 0, 5, 0, -1, 9))
    assert CRS.from_wkt(fp.crs).to_epsg() == 25832
    assert fp.georeferenced
    with pytest.raises(ArgumentError, match="either transform= or pixel_size="):
        floorplan_from_array(PLAN, transform=Affine.identity(), pixel_size=1.0)
    with pytest.raises(ArgumentError, match="crs='not a crs'"):
        floorplan_from_array(PLAN, crs="not a crs")
    with pytest.raises(ArgumentError, match="affine.Affine"):
        floorplan_from_array(PLAN, transform=(1, 0, 0, 0, 1, 0))
    with pytest.raises(ArgumentError, match="degenerate"):
        floorplan_from_array(PLAN, transform=Affine(0, 0, 0, 0, 0, 0))
    with pytest.raises(ArgumentError, match="pixel_size must be a positive number"):
        floorplan_from_array(PLAN, pixel_size=-1)
    with pytest.raises(ArgumentError, match="free_threshold must be a number"):
        floorplan_from_array(PLAN, free_threshold="250")
    with pytest.raises(ArgumentError, match="invert must be True or False"):
        floorplan_from_array(PLAN, invert="yes")
    with pytest.raises(FloorplanError, match="shape"):
        floorplan_from_array(np.zeros((2, 2, 2, 2), np.uint8))
    with pytest.raises(FloorplanError, match="dtype"):
        floorplan_from_array(np.array([["a", "b"]]))


@settings(max_examples=40, deadline=None)
@given(
    hnp.arrays(np.uint8, hnp.array_shapes(min_dims=2, max_dims=2, min_side=1, max_side=8)),
    st.integers(0, 255),
)
def test_threshold_and_invert_are_complementary(grey, threshold):
    expected = grey >= threshold
    if expected.any():
        fp = floorplan_from_array(grey, free_threshold=threshold)
        np.testing.assert_array_equal(fp.free, expected)
        assert fp.free_area == expected.sum()
    if (~expected).any():
        inv = floorplan_from_array(grey, free_threshold=threshold, invert=True)
        np.testing.assert_array_equal(inv.free, ~expected)


# ---------------------------------------------------------------------------
# read_floorplan: GDAL rasters
# ---------------------------------------------------------------------------


def test_geotiff_roundtrip_keeps_crs_and_transform(tmp_path):
    t = Affine(0.05, 0.0, 500000.0, 0.0, -0.05, 5700000.0)
    path = write_raster(tmp_path / "plan.tif", PLAN, transform=t, crs="EPSG:25832")
    fp = read_floorplan(path)
    np.testing.assert_array_equal(fp.free, PLAN_FREE)
    assert fp.free.flags.c_contiguous
    assert CRS.from_wkt(fp.crs).to_epsg() == 25832
    assert tuple(fp.transform)[:6] == pytest.approx(tuple(t)[:6])
    assert fp.georeferenced
    assert fp.pixel_size == pytest.approx((0.05, 0.05))
    assert fp.free_area == pytest.approx(5 * 0.05 * 0.05)
    assert "plan.tif" in fp.source and "GTiff" in fp.source and "250" in fp.source
    with pytest.raises(ArgumentError, match="pixel_size=0.1 conflicts with the georeferencing"):
        read_floorplan(path, pixel_size=0.1)


@pytest.mark.parametrize(
    "dtype, nodata",
    [(np.uint8, None), (np.uint16, 0), (np.int32, -1), (np.uint32, 7), (np.float32, -9999.0),
     (np.float64, None)],
)
def test_write_raster_keeps_dtype_and_is_compressed(tmp_path, dtype, nodata):
    data = np.arange(12, dtype=dtype).reshape(3, 4)
    t = Affine(2.0, 0.0, 10.0, 0.0, -2.0, 50.0)
    path = write_raster(tmp_path / "out.tiff", data, transform=t, crs="EPSG:4326", nodata=nodata)
    assert path == tmp_path / "out.tiff"
    with rasterio.open(path) as ds:
        assert ds.dtypes[0] == np.dtype(dtype).name
        np.testing.assert_array_equal(ds.read(1), data)
        assert ds.nodata == nodata
        assert ds.crs.to_epsg() == 4326
        assert ds.transform == t
        assert ds.compression.name.lower() == "deflate"
        assert ds.profile["tiled"]
    assert listing(tmp_path) == ["out.tiff"]


def test_write_raster_conversions_and_errors(tmp_path):
    path = write_raster(tmp_path / "b.tif", np.eye(3, dtype=bool), transform=None, crs=None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotGeoreferencedWarning)
        with rasterio.open(path) as ds:
            assert ds.dtypes[0] == "uint8"
            assert ds.crs is None
            np.testing.assert_array_equal(ds.read(1), np.eye(3))
    path = write_raster(tmp_path / "i.tif", np.array([[1, 2]], np.int64), transform=None, crs=None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotGeoreferencedWarning)
        with rasterio.open(path) as ds:
            assert ds.dtypes[0] == "int32"
    with pytest.raises(ArgumentError, match="outside the int32 range"):
        write_raster(tmp_path / "big.tif", np.array([[2**40]], np.int64), transform=None, crs=None)
    with pytest.raises(ArgumentError, match="nodata=300 does not fit the uint8"):
        write_raster(tmp_path / "n.tif", PLAN, transform=None, crs=None, nodata=300)
    with pytest.raises(ArgumentError, match="shape"):
        write_raster(tmp_path / "s.tif", np.zeros(3), transform=None, crs=None)
    assert sorted(listing(tmp_path)) == ["b.tif", "i.tif"]


def test_ungeoreferenced_png_identity_or_pixel_size(tmp_path):
    path = write_test_raster(tmp_path / "plan.png", PLAN, driver="PNG")
    fp = read_floorplan(path)
    np.testing.assert_array_equal(fp.free, PLAN_FREE)
    assert fp.transform.is_identity
    assert fp.crs is None and not fp.georeferenced
    fp = read_floorplan(path, pixel_size=0.05)
    assert tuple(fp.transform)[:6] == pytest.approx((0.05, 0.0, 0.0, 0.0, -0.05, 4 * 0.05))
    assert fp.crs is None
    assert "pixel_size 0.05" in fp.source


WORLD = "0.5\n0.0\n0.0\n-0.5\n100.25\n199.75\n"  # upper-left pixel CENTRE (100.25, 199.75)
WORLD_CORNER = (0.5, 0.0, 100.0, 0.0, -0.5, 200.0)


@pytest.mark.parametrize(
    "driver, ext, world_ext",
    [("PNG", "png", "pgw"), ("PNG", "png", "wld"), ("PNM", "pgm", "pgw"), ("PNM", "pgm", "pmw"),
     ("BMP", "bmp", "bpw"), ("GTiff", "tif", "tfw")],
)
def test_world_file_gives_corner_transform(tmp_path, driver, ext, world_ext):
    path = write_test_raster(tmp_path / f"plan.{ext}", PLAN, driver=driver)
    (tmp_path / f"plan.{world_ext}").write_text(WORLD)
    fp = read_floorplan(path)
    np.testing.assert_array_equal(fp.free, PLAN_FREE)
    assert tuple(fp.transform)[:6] == pytest.approx(WORLD_CORNER)
    assert fp.georeferenced and fp.crs is None
    with pytest.raises(ArgumentError, match="conflicts with the georeferencing"):
        read_floorplan(path, pixel_size=1.0)


def test_pgm_without_world_file_is_identity(tmp_path):
    # GDAL's PNM driver reports no geotransform; rasterio then returns junk,
    # which must not leak into the Floorplan.
    path = write_test_raster(tmp_path / "plan.pgm", PLAN, driver="PNM")
    fp = read_floorplan(path)
    assert fp.transform.is_identity and not fp.georeferenced


def test_bad_world_file(tmp_path):
    path = write_test_raster(tmp_path / "plan.pgm", PLAN, driver="PNM")
    (tmp_path / "plan.pgw").write_text("1\n0\n0\n")
    with pytest.raises(FormatError, match="plan.pgw must hold 6 numbers"):
        read_floorplan(path)


def test_rgb_luma(tmp_path):
    pixels = [
        (255, 255, 255),  # 255 free
        (250, 250, 250),  # 250 free
        (255, 255, 240),  # (76245 + 149685 + 27360 + 500) // 1000 = 253 free
        (250, 250, 200),  # (74750 + 146750 + 22800 + 500) // 1000 = 244 blocked
        (240, 255, 255),  # (71760 + 149685 + 29070 + 500) // 1000 = 251 free
        (255, 245, 255),  # (76245 + 143815 + 29070 + 500) // 1000 = 249 blocked
        (255, 0, 0),  # 76 blocked
        (0, 0, 0),  # blocked
    ]
    rgb = np.array(pixels, np.uint8).T.reshape(3, 2, 4)
    expected = np.array([True, True, True, False, True, False, False, False]).reshape(2, 4)
    fp = read_floorplan(write_test_raster(tmp_path / "rgb.png", rgb, driver="PNG"))
    np.testing.assert_array_equal(fp.free, expected)
    assert "RGB" in fp.source
    # Same data as a GeoTIFF (PHOTOMETRIC=RGB) gives the same mask.
    fp = read_floorplan(write_test_raster(tmp_path / "rgb.tif", rgb))
    np.testing.assert_array_equal(fp.free, expected)


def test_rgba_alpha_zero_is_blocked(tmp_path):
    rgba = np.array(
        [(255, 255, 255, 255), (255, 255, 255, 0), (255, 255, 255, 128), (0, 0, 0, 255)], np.uint8
    ).T.reshape(4, 1, 4)
    fp = read_floorplan(write_test_raster(tmp_path / "rgba.png", rgba, driver="PNG"))
    np.testing.assert_array_equal(fp.free, [[True, False, True, False]])
    assert "RGBA" in fp.source


def test_grey_alpha(tmp_path):
    grey = np.array([[255, 255, 250, 0]], np.uint8)
    alpha = np.array([[255, 0, 1, 255]], np.uint8)
    fp = read_floorplan(write_test_raster(tmp_path / "la.png", np.stack([grey, alpha]), driver="PNG"))
    np.testing.assert_array_equal(fp.free, [[True, False, True, False]])
    assert "grey + alpha" in fp.source


def test_palette_expanded_through_colour_table(tmp_path):
    index = np.array([[0, 1, 2, 3, 4, 1]], np.uint8)
    cmap = {
        0: (0, 0, 0, 255),
        1: (255, 255, 255, 255),
        2: (250, 250, 250, 255),
        3: (255, 0, 0, 255),  # luma 76: blocked
        4: (255, 255, 255, 0),  # transparent white: blocked
    }
    path = write_test_raster(tmp_path / "p.png", index, driver="PNG", colormap=cmap)
    fp = read_floorplan(path)
    np.testing.assert_array_equal(fp.free, [[False, True, True, False, False, True]])
    assert "palette" in fp.source
    # band=1 skips colour conversion: raw indexes against the threshold.
    fp = read_floorplan(path, band=1, free_threshold=2)
    np.testing.assert_array_equal(fp.free, [[False, False, True, True, False, False]])


def test_threshold_and_invert(tmp_path):
    ramp = np.array([[0, 100, 128, 200, 255]], np.uint8)
    path = write_test_raster(tmp_path / "ramp.tif", ramp)
    np.testing.assert_array_equal(read_floorplan(path).free, [[False, False, False, False, True]])
    np.testing.assert_array_equal(
        read_floorplan(path, free_threshold=128).free, [[False, False, True, True, True]]
    )
    fp = read_floorplan(path, free_threshold=128, invert=True)
    np.testing.assert_array_equal(fp.free, [[True, True, False, False, False]])
    assert "inverted" in fp.source


def test_band_choice(tmp_path):
    red = np.array([[255, 0, 255]], np.uint8)
    green = np.array([[0, 255, 255]], np.uint8)
    blue = np.array([[0, 0, 255]], np.uint8)
    path = write_test_raster(tmp_path / "rgb.tif", np.stack([red, green, blue]))
    np.testing.assert_array_equal(read_floorplan(path, band=2).free, [[False, True, True]])
    np.testing.assert_array_equal(read_floorplan(path, band=1).free, [[True, False, True]])
    assert "band 2" in read_floorplan(path, band=2).source
    with pytest.raises(BandError, match=r"band=4 is out of range.*3 band\(s\) \(1\.\.3\)"):
        read_floorplan(path, band=4)
    with pytest.raises(BandError, match="band=0 is out of range"):
        read_floorplan(path, band=0)
    with pytest.raises(ArgumentError, match="band must be a 1-based band number"):
        read_floorplan(path, band=1.5)


def test_many_bands_need_band(tmp_path):
    data = np.full((5, 2, 2), 255, np.uint8)
    data[2, 0, 0] = 0
    path = write_test_raster(tmp_path / "multi.tif", data, photometric="MINISBLACK")
    with pytest.raises(BandError, match=r"has 5 bands; pass band=K \(1\.\.5\)"):
        read_floorplan(path)
    np.testing.assert_array_equal(read_floorplan(path, band=3).free, [[False, True], [True, True]])


def test_contradicting_colour_interpretation_needs_band(tmp_path):
    data = np.full((3, 2, 2), 255, np.uint8)
    path = write_test_raster(
        tmp_path / "bgr.tif", data, photometric="MINISBLACK",
        colorinterp=[ColorInterp.blue, ColorInterp.green, ColorInterp.red],
    )
    with pytest.raises(BandError, match=r"colour interpretation \(blue, green, red\).*pass band=K"):
        read_floorplan(path)


def test_nodata_is_blocked(tmp_path):
    grey = np.array([[255, 255, 7, 0]], np.uint8)
    path = write_test_raster(tmp_path / "nd.tif", grey, nodata=7)
    np.testing.assert_array_equal(read_floorplan(path).free, [[True, True, False, False]])
    # Nodata stays blocked after inverting, and also with band=.
    inv = read_floorplan(path, invert=True)
    np.testing.assert_array_equal(inv.free, [[False, False, False, True]])
    np.testing.assert_array_equal(read_floorplan(path, band=1).free, [[True, True, False, False]])
    path = write_test_raster(tmp_path / "nd255.tif", grey, nodata=255)
    fp = read_floorplan(path, free_threshold=5)
    np.testing.assert_array_equal(fp.free, [[False, False, True, False]])
    assert "nodata" in fp.source


@pytest.mark.parametrize("driver, ext", [("GTiff", "tif"), ("PNG", "png")])
def test_one_bit_data_nonzero_is_free(tmp_path, driver, ext):
    bits = np.array([[0, 1, 1], [1, 0, 1]], np.uint8)
    path = write_test_raster(tmp_path / f"bits.{ext}", bits, driver=driver, nbits=1)
    fp = read_floorplan(path)
    np.testing.assert_array_equal(fp.free, bits.astype(bool))
    # GDAL gives 1-bit PNG as 0/1 grey and 1-bit GeoTIFF as a black/white palette.
    assert "0/1 mask" in fp.source or "palette" in fp.source
    np.testing.assert_array_equal(read_floorplan(path, invert=True).free, ~bits.astype(bool))


def test_uint16_default_threshold(tmp_path):
    grey = np.array([[0, 64249, 64250, 65535]], np.uint16)
    path = write_test_raster(tmp_path / "g16.tif", grey)
    np.testing.assert_array_equal(read_floorplan(path).free, [[False, False, True, True]])


def test_float_raster_needs_threshold(tmp_path):
    dem = np.array([[0.0, 0.4, 0.6, 1.0]], np.float32)
    path = write_test_raster(tmp_path / "dem.tif", dem)
    with pytest.raises(FormatError, match=r"floating-point raster \(e.g. a DEM\); pass free_threshold="):
        read_floorplan(path)
    np.testing.assert_array_equal(
        read_floorplan(path, free_threshold=0.5).free, [[False, False, True, True]]
    )


def test_int16_raster_without_default_threshold(tmp_path):
    path = write_test_raster(tmp_path / "i16.tif", np.array([[-5, 300, 2]], np.int16))
    with pytest.raises(FormatError, match="int16 values and there is no default threshold"):
        read_floorplan(path)


# ---------------------------------------------------------------------------
# read_floorplan: bad input
# ---------------------------------------------------------------------------


def test_missing_file(tmp_path):
    with pytest.raises(InputFileError, match="nothere.tif does not exist"):
        read_floorplan(tmp_path / "nothere.tif")
    with pytest.raises(FileNotFoundError):  # the builtin it also derives from
        read_floorplan(tmp_path / "nothere.png")


def test_folder_is_not_a_floorplan(tmp_path):
    with pytest.raises(InputFileError, match="is a folder"):
        read_floorplan(tmp_path)


def test_unreadable_file(tmp_path):
    bad = tmp_path / "plan.tif"
    bad.write_text("this is not a raster\n")
    with pytest.raises(FormatError, match=r"cannot read .*plan.tif as a raster.*supported: GeoTIFF"):
        read_floorplan(bad)
    empty = tmp_path / "empty.png"
    empty.write_bytes(b"")
    with pytest.raises(FormatError, match="empty.png"):
        read_floorplan(empty)


def test_no_free_pixel(tmp_path):
    path = write_test_raster(tmp_path / "dark.tif", np.full((3, 3), 100, np.uint8))
    with pytest.raises(FloorplanError, match="no free pixel with free_threshold=250; check the threshold or try invert=True"):
        read_floorplan(path)


def test_all_free_file(tmp_path):
    path = write_test_raster(tmp_path / "white.png", np.full((3, 3), 255, np.uint8), driver="PNG")
    with pytest.raises(FloorplanError, match="every pixel is free.*invert=True.*no walls"):
        read_floorplan(path)


def test_memory_limit_checked_before_reading(tmp_path, monkeypatch):
    path = write_test_raster(tmp_path / "plan.tif", PLAN)

    def no_read(*args, **kwargs):
        raise AssertionError("pixels were read before the memory check")

    monkeypatch.setenv("INDOORTOPO_MEMORY_LIMIT", str(4 * 5 * 40 - 1))
    monkeypatch.setattr(rasterio.io.DatasetReader, "read", no_read)
    with pytest.raises(MemoryLimitError, match=r"reading .*plan.tif needs about 800 bytes.*799 bytes available; crop"):
        read_floorplan(path)
    monkeypatch.undo()  # reading allowed again
    monkeypatch.setenv("INDOORTOPO_MEMORY_LIMIT", str(4 * 5 * 40))  # exactly enough
    np.testing.assert_array_equal(read_floorplan(path).free, PLAN_FREE)


def test_errors_share_the_root_class(tmp_path):
    with pytest.raises(IndoorTopoError):
        read_floorplan(tmp_path / "missing.tif")


# ---------------------------------------------------------------------------
# ROS map_server YAML
# ---------------------------------------------------------------------------

# 2 rows x 4 cols: free (254), unknown (205), occupied (0), free (255); then 49, 50, 0, 254.
ROS_IMAGE = np.array([[254, 205, 0, 255], [49, 50, 0, 254]], np.uint8)


def ros_map(tmp_path, *, negate=0, origin=(-1.0, 2.0, 0.0), extra="", image="maps/floor.pgm", write_image=True):
    if write_image:
        (tmp_path / "maps").mkdir(exist_ok=True)
        write_test_raster(tmp_path / image, ROS_IMAGE, driver="PNM")
    yaml_path = tmp_path / "floor.yaml"
    yaml_path.write_text(
        f"image: {image}\nresolution: 0.1\norigin: [{origin[0]}, {origin[1]}, {origin[2]}]\n"
        f"negate: {negate}\noccupied_thresh: 0.65\nfree_thresh: 0.196\n{extra}"
    )
    return yaml_path


def test_ros_yaml_negate0(tmp_path):
    fp = read_floorplan(ros_map(tmp_path))
    # p = (255 - v) / 255 < 0.196  <=>  v > 205.02: 254, 255 free; 205 unknown; 49, 50, 0 occupied.
    np.testing.assert_array_equal(fp.free, [[True, False, False, True], [False, False, False, True]])
    assert fp.crs is None
    # Lower-left pixel corner (col 0, row 2) is the origin; y up.
    assert tuple(fp.transform)[:6] == pytest.approx((0.1, 0.0, -1.0, 0.0, -0.1, 2.2))
    assert fp.pixel_size == pytest.approx((0.1, 0.1))
    assert "ROS" in fp.source and "negate 0" in fp.source


def test_ros_yaml_negate1(tmp_path):
    fp = read_floorplan(ros_map(tmp_path, negate=1))
    # p = v / 255 < 0.196: 0 and 49 (0.192) free, 50 (0.19608) not.
    np.testing.assert_array_equal(fp.free, [[False, False, True, False], [True, False, True, False]])


def test_ros_yaml_yaw_rotates_about_origin(tmp_path):
    fp = read_floorplan(ros_map(tmp_path, origin=(1.0, 1.0, math.pi / 2)))
    t = fp.transform
    lower_left = (t.a * 0 + t.b * 2 + t.c, t.d * 0 + t.e * 2 + t.f)
    lower_right = (t.a * 4 + t.b * 2 + t.c, t.d * 4 + t.e * 2 + t.f)
    assert lower_left == pytest.approx((1.0, 1.0))
    # The image's x axis (4 cols * 0.1 m) now points along +y.
    assert lower_right == pytest.approx((1.0, 1.4))


def test_ros_yaml_raw_mode(tmp_path):
    fp = read_floorplan(ros_map(tmp_path, negate=1, extra="mode: raw\n"))
    # raw with negate 1: value = 255 - v; free where value == 0, i.e. v == 255.
    np.testing.assert_array_equal(fp.free, [[False, False, False, True], [False, False, False, False]])


def test_ros_yaml_errors(tmp_path):
    with pytest.raises(InputFileError, match=r"floor.yaml names the image .*missing.pgm, which does not exist"):
        read_floorplan(ros_map(tmp_path, image="missing.pgm", write_image=False))
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: x.pgm\nresolution: 0.05\n")
    with pytest.raises(FormatError, match="bad.yaml lacks the key 'origin'"):
        read_floorplan(bad)
    bad.write_text("image: [unclosed\n")
    with pytest.raises(FormatError, match="not valid YAML"):
        read_floorplan(bad)
    bad.write_text("- just\n- a list\n")
    with pytest.raises(FormatError, match="must be a mapping"):
        read_floorplan(bad)
    with pytest.raises(FormatError, match="'negate' must be 0 or 1"):
        read_floorplan(ros_map(tmp_path, negate=2))
    with pytest.raises(FormatError, match="'mode' must be trinary, scale or raw"):
        read_floorplan(ros_map(tmp_path, extra="mode: fancy\n"))
    good = ros_map(tmp_path)
    with pytest.raises(ArgumentError, match="pixel_size= does not apply to the ROS map YAML"):
        read_floorplan(good, pixel_size=0.05)
    with pytest.raises(ArgumentError, match="free_threshold= does not apply"):
        read_floorplan(good, free_threshold=100)


# ---------------------------------------------------------------------------
# Hostile YAML and numbers that are not finite (issue 18)
# ---------------------------------------------------------------------------

# Nine levels of nine aliases: 9**9 (387 million) strings once expanded, in 12 lines.
ALIAS_BOMB = "a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
    f"{b}: &{b} [{', '.join([f'*{a}'] * 9)}]\n" for a, b in zip("abcdefgh", "bcdefghi"))


def _cli(argv, capsys):
    from indoortopo.cli import main
    status = main(argv)
    return status, capsys.readouterr().err


@pytest.mark.parametrize("key", ["origin", "image"])
def test_ros_yaml_alias_bomb_is_refused_with_status_2(tmp_path, key, capsys):
    good = {"origin": "[0, 0, 0]", "image": "maps/floor.pgm"}
    ros_map(tmp_path)  # the image
    doc = tmp_path / "bomb.yaml"
    doc.write_text(ALIAS_BOMB + "resolution: 0.1\n" + "".join(
        f"{k}: {'*i' if k == key else v}\n" for k, v in good.items()))
    with pytest.raises(FormatError, match=r"bomb.yaml expands to more than \d+ values through its aliases"):
        read_floorplan(doc)
    out = tmp_path / "rooms.gpkg"
    status, err = _cli(["rooms", str(doc), "-o", str(out), "-q"], capsys)
    assert status == 2 and "billion laughs" in err and len(err) < 400
    assert not out.exists()


def test_yaml_expansion_limit_counts_every_use_of_an_anchor(tmp_path, monkeypatch):
    monkeypatch.setattr(tio.formats, "YAML_MAX_NODES", 1000)
    f = tmp_path / "m.yaml"
    # a shared mapping used 10 times: 1 + 10 * (1 + 2 * 2 + 2) + ... nodes, well under 1000
    f.write_text("d: &d {pixel_size: 0.05, band: 1}\nplans:\n"
                 + "".join(f"  - {{<<: *d, path: p{i}.tif}}\n" for i in range(10)))
    doc = tio.read_yaml(f)
    assert doc["plans"][9] == {"pixel_size": 0.05, "band": 1, "path": "p9.tif"}
    # 4 levels of 6 aliases: 6**4 = 1296 leaves > 1000, although the file has 5 short lines
    f.write_text("a: &a [x, x, x, x, x, x]\n" + "".join(
        f"{b}: &{b} [{', '.join([f'*{a}'] * 6)}]\n" for a, b in zip("abc", "bcd")))
    with pytest.raises(FormatError, match="m.yaml expands to more than 1000 values"):
        tio.read_yaml(f)


def test_yaml_that_contains_itself_or_is_too_large_is_refused(tmp_path, monkeypatch):
    f = tmp_path / "floor.yaml"
    f.write_text("image: x.pgm\nresolution: 0.1\norigin: &o [0, 0, *o]\n")
    with pytest.raises(FormatError, match="alias .* inside its own anchor"):
        read_floorplan(f)
    monkeypatch.setattr(tio.formats, "YAML_MAX_BYTES", 100)
    f.write_text("image: x.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n# " + "padding " * 20 + "\n")
    with pytest.raises(FormatError, match=r"floor.yaml has 210 bytes, more than the 100 bytes a YAML file may have"):
        read_floorplan(f)
    f.write_bytes(b"image: \xff\xfe.pgm\n")
    with pytest.raises(FormatError, match="not UTF-8"):
        read_floorplan(f)


def test_error_messages_quote_a_bounded_part_of_a_value(tmp_path):
    f = tmp_path / "floor.yaml"
    f.write_text("image: [" + ", ".join(f"name{i}" for i in range(5000)) + "]\nresolution: 0.1\n"
                 "origin: [0, 0, 0]\n")
    with pytest.raises(FormatError, match=r"'image' must be a file name, got \['name0', 'name1'") as exc:
        read_floorplan(f)
    assert len(str(exc.value)) < 300 and "name4999" not in str(exc.value)
    assert tio.short_repr("x" * 10_000, limit=30) == "'" + "x" * 26 + "..."


@pytest.mark.parametrize("text, key", [
    ("origin: [.inf, 0, 0]", "origin x"), ("origin: [0, -.inf, 0]", "origin y"),
    ("origin: [0, 0, .nan]", "origin yaw"), ("resolution: .inf", "resolution"),
    ("free_thresh: .nan", "free_thresh"), ("occupied_thresh: .nan", "occupied_thresh")])
def test_ros_yaml_numbers_must_be_finite(tmp_path, text, key, capsys):
    yaml_path = ros_map(tmp_path)
    name = text.split(":")[0]
    lines = [ln for ln in yaml_path.read_text().splitlines() if not ln.startswith(name + ":")]
    yaml_path.write_text("\n".join(lines + [text]) + "\n")
    with pytest.raises(FormatError, match=rf"ROS map YAML .*floor.yaml: '{key}' must be a finite number"):
        read_floorplan(yaml_path)
    out = tmp_path / "rooms.gpkg"
    status, err = _cli(["rooms", str(yaml_path), "-o", str(out), "-q"], capsys)
    assert status == 2 and f"'{key}' must be a finite number" in err and not out.exists()


def test_finite_number():
    assert tio.finite_number(3, "level", "b.yaml", integer=True) == 3
    assert tio.finite_number(2.0, "level", "b.yaml", integer=True) == 2
    for bad in (float("nan"), float("inf"), 10**400, True, "1", None, [1]):
        with pytest.raises(FormatError, match="b.yaml: 'x' must be a finite number"):
            tio.finite_number(bad, "x", "b.yaml")
    with pytest.raises(FormatError, match="b.yaml: 'level' must be an integer, got 1.5"):
        tio.finite_number(1.5, "level", "b.yaml", integer=True)


def test_zero_scale_geotransform_names_the_transform_not_pixel_size(tmp_path, capsys):
    path = write_test_raster(tmp_path / "plan.tif", PLAN, crs="EPSG:25832",
                             transform=Affine(0.0, 0.0, 5e5, 0.0, 0.0, 5.6e6))
    with pytest.raises(FormatError, match=r"the geotransform of raster .*plan.tif has a zero pixel size") as exc:
        read_floorplan(path)
    assert "pixel_size" not in str(exc.value) and "gdal_edit.py" in str(exc.value)
    status, err = _cli(["rooms", str(path), "-o", str(tmp_path / "r.gpkg"), "-q"], capsys)
    assert status == 2 and "geotransform" in err and "pixel_size" not in err
    png = write_test_raster(tmp_path / "plan.pgm", PLAN, driver="PNM")
    (tmp_path / "plan.pgw").write_text("0.0\n0.0\n0.0\n0.0\n100.0\n200.0\n")
    with pytest.raises(FormatError, match=r"world file .*plan.pgw \(A, D, B, E = 0, 0, 0, 0\) has a zero"):
        read_floorplan(png)
    (tmp_path / "plan.pgw").write_text("0.5\n0.5\n1.0\n1.0\n100.0\n200.0\n")  # both axes along one line
    with pytest.raises(FormatError, match="collapses the image onto a line"):
        read_floorplan(png)


def test_floorplan_in_a_geographic_crs_is_refused(tmp_path, capsys):
    path = write_test_raster(tmp_path / "wgs84.tif", PLAN, crs="EPSG:4326",
                             transform=Affine(1e-6, 0.0, 7.0, 0.0, -1e-6, 48.0))
    with pytest.raises(FloorplanError, match=r"wgs84.tif is in the geographic CRS WGS 84 \(EPSG:4326\)") as exc:
        read_floorplan(path)
    assert "gdalwarp -t_srs" in str(exc.value) and "Warp (Reproject)" in str(exc.value)
    out = tmp_path / "r.gpkg"
    status, err = _cli(["rooms", str(path), "-o", str(out), "-q"], capsys)
    assert status == 2 and "geographic CRS" in err and not out.exists()
    utm = write_test_raster(tmp_path / "utm.tif", PLAN, crs="EPSG:25832",
                            transform=Affine(0.05, 0.0, 5e5, 0.0, -0.05, 5.6e6))
    assert read_floorplan(utm).crs is not None


# ---------------------------------------------------------------------------
# Moving AI .map
# ---------------------------------------------------------------------------

MOVINGAI = "type octile\nheight 3\nwidth 4\nmap\n.G@S\nTWO.\n@@..\n"
MOVINGAI_FREE = np.array(
    [[True, True, False, True], [False, False, False, True], [False, False, True, True]]
)


def test_movingai_map(tmp_path):
    path = tmp_path / "tiny.map"
    path.write_text(MOVINGAI)
    fp = read_floorplan(path)
    np.testing.assert_array_equal(fp.free, MOVINGAI_FREE)
    assert fp.transform.is_identity and fp.crs is None
    assert "Moving AI" in fp.source
    fp = read_floorplan(path, pixel_size=2.0)
    assert tuple(fp.transform)[:6] == (2.0, 0.0, 0.0, 0.0, -2.0, 6.0)
    with pytest.raises(ArgumentError, match="free_threshold= does not apply to the Moving AI map"):
        read_floorplan(path, free_threshold=3)


def test_movingai_crlf(tmp_path):
    path = tmp_path / "crlf.map"
    path.write_bytes(MOVINGAI.replace("\n", "\r\n").encode())
    np.testing.assert_array_equal(read_floorplan(path).free, MOVINGAI_FREE)


@pytest.mark.parametrize(
    "text, message",
    [
        ("type octile\nheight 3\nmap\n....\n", r"line 3: the header lacks width"),
        ("type octile\nheight x\nwidth 4\nmap\n", r"line 2: expected 'height H', 'width W' or 'map'"),
        ("type octile\nheight 3\nwidth 4\n", r"line 4: file ends before the 'map' line"),
        ("type octile\nheight 3\nwidth 4\nmap\n.G@S\nTW.\n@@..\n", r"line 6: row 1 has 3 cells, the header says width 4"),
        ("type octile\nheight 3\nwidth 4\nmap\n.G@S\nTWO.\n", r"line 7: file ends after 2 of 3 map rows"),
        (MOVINGAI + "....\n", r"line 8: more rows than the header's height 3"),
        ("type\nheight 3\n", r"line 1: expected 'type octile'"),
    ],
)
def test_movingai_errors(tmp_path, text, message):
    path = tmp_path / "bad.map"
    path.write_text(text)
    with pytest.raises(FormatError, match=message):
        read_floorplan(path)


def test_dot_map_that_is_not_movingai_goes_to_gdal(tmp_path):
    path = tmp_path / "other.map"
    path.write_text("hello\n")
    with pytest.raises(FormatError, match="cannot read .*other.map as a raster"):
        read_floorplan(path)


# ---------------------------------------------------------------------------
# Output paths
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, driver",
    [("rooms.gpkg", "GPKG"), ("ROOMS.GPKG", "GPKG"), ("rooms.shp", "ESRI Shapefile"), ("shapes", "ESRI Shapefile")],
)
def test_vector_driver(tmp_path, name, driver):
    assert vector_driver(tmp_path / name) == driver


def test_vector_driver_existing_folder_and_unknown_suffix(tmp_path):
    folder = tmp_path / "out.d"
    folder.mkdir()
    assert vector_driver(folder) == "ESRI Shapefile"
    with pytest.raises(OutputPathError, match=r"use a .gpkg file \(GeoPackage\), a .shp file or a folder"):
        vector_driver(tmp_path / "rooms.geojson")


def test_check_output_path(tmp_path):
    assert check_output_path(tmp_path / "a.tif", "raster") == tmp_path / "a.tif"
    assert check_output_path(str(tmp_path / "a.json"), "json") == tmp_path / "a.json"
    assert check_output_path(tmp_path / "new_folder", "vector") == tmp_path / "new_folder"
    with pytest.raises(OutputPathError, match=r"the folder .*nope does not exist; create it or choose another path"):
        check_output_path(tmp_path / "nope" / "a.tif", "raster")
    with pytest.raises(OutputPathError, match=r"raster output .*a.png must end in .tif or .tiff"):
        check_output_path(tmp_path / "a.png", "raster")
    with pytest.raises(OutputPathError, match=r"must end in .txt or .csv or .md"):
        check_output_path(tmp_path / "a", "text")
    with pytest.raises(OutputPathError, match="is a folder"):
        check_output_path(tmp_path, "json")
    (tmp_path / "dir.gpkg").mkdir()
    with pytest.raises(OutputPathError, match="is a folder"):
        check_output_path(tmp_path / "dir.gpkg", "vector")
    (tmp_path / "plainfile").write_text("x")
    with pytest.raises(OutputPathError, match="is a file; shapefile output needs a folder"):
        check_output_path(tmp_path / "plainfile", "vector")
    with pytest.raises(ArgumentError, match="kind='docx' is unknown"):
        check_output_path(tmp_path / "a.docx", "docx")
    with pytest.raises(OutputPathError, match="does not exist"):
        write_json(tmp_path / "missing" / "x.json", {})


# ---------------------------------------------------------------------------
# Writers
# ---------------------------------------------------------------------------


def sample_layers(crs="EPSG:25832"):
    rooms = gpd.GeoDataFrame(
        {"room_id": [1, 2], "area_m2": [1.0, 2.0]},
        geometry=[sg.box(0, 0, 1, 1), sg.MultiPolygon([sg.box(2, 2, 3, 3), sg.box(4, 4, 5, 5)])],
        crs=crs,
    )
    doors = gpd.GeoDataFrame(
        {"door_id": [7]}, geometry=[sg.LineString([(1, 0), (1, 1)])], crs=crs
    )
    return {"rooms": rooms, "doors": doors}


def test_write_layers_gpkg(tmp_path):
    out = write_layers(tmp_path / "topo.gpkg", sample_layers())
    assert out == [tmp_path / "topo.gpkg"]
    assert listing(tmp_path) == ["topo.gpkg"]
    assert list_layers(out[0]) == ["doors", "rooms"]
    rooms = gpd.read_file(out[0], layer="rooms")
    assert sorted(rooms["room_id"]) == [1, 2]
    assert rooms.crs.to_epsg() == 25832
    assert rooms.geometry.area.sum() == pytest.approx(3.0)
    doors = gpd.read_file(out[0], layer="doors")
    assert doors["door_id"].tolist() == [7]


def test_write_layers_gpkg_empty_layer_and_no_crs(tmp_path):
    layers = sample_layers(crs=None)
    layers["doors"] = layers["doors"].iloc[:0]
    out = write_layers(tmp_path / "topo.gpkg", layers)
    assert len(gpd.read_file(out[0], layer="doors")) == 0
    assert len(gpd.read_file(out[0], layer="rooms")) == 2


def test_write_layers_shapefile_folder(tmp_path):
    folder = tmp_path / "shapes"
    out = write_layers(folder, sample_layers())
    assert out == [folder / "rooms.shp", folder / "doors.shp"]
    names = listing(folder)
    assert {"rooms.shp", "rooms.shx", "rooms.dbf", "rooms.prj", "doors.shp"} <= set(names)
    assert not [n for n in names if n.startswith(".")]
    assert listing(tmp_path) == ["shapes"]
    rooms = gpd.read_file(folder / "rooms.shp")
    assert sorted(rooms["room_id"]) == [1, 2]
    assert rooms.crs.to_epsg() == 25832
    # Rewriting without a CRS must not leave the old .prj behind.
    write_layers(folder, sample_layers(crs=None))
    assert "rooms.prj" not in listing(folder)
    assert gpd.read_file(folder / "rooms.shp").crs is None


def test_write_layers_shp_path_writes_siblings(tmp_path):
    out = write_layers(tmp_path / "plan.shp", sample_layers())
    assert out == [tmp_path / "plan_rooms.shp", tmp_path / "plan_doors.shp"]
    assert gpd.read_file(out[1])["door_id"].tolist() == [7]
    assert not [n for n in listing(tmp_path) if n.startswith(".")]


def test_write_layers_long_field_name(tmp_path):
    layers = sample_layers()
    layers["rooms"]["perimeter_m"] = [4.0, 8.0]
    with pytest.raises(OutputPathError, match="field 'perimeter_m' of layer 'rooms' is longer than the 10"):
        write_layers(tmp_path / "shapes", layers)
    assert listing(tmp_path) == []
    # GeoPackage has no such limit.
    out = write_layers(tmp_path / "ok.gpkg", layers)
    assert "perimeter_m" in gpd.read_file(out[0], layer="rooms").columns


def test_write_layers_bad_arguments(tmp_path):
    with pytest.raises(ArgumentError, match="non-empty mapping"):
        write_layers(tmp_path / "a.gpkg", {})
    with pytest.raises(ArgumentError, match="layer name 'a/b'"):
        write_layers(tmp_path / "a.gpkg", {"a/b": sample_layers()["rooms"]})
    with pytest.raises(ArgumentError, match="must be a geopandas.GeoDataFrame"):
        write_layers(tmp_path / "a.gpkg", {"rooms": [1, 2]})
    with pytest.raises(OutputPathError, match="use a .gpkg file"):
        write_layers(tmp_path / "a.kml", sample_layers())
    assert listing(tmp_path) == []


def failing_to_file(monkeypatch):
    """Make GeoDataFrame.to_file write the 'rooms' layer, then fail on 'doors'."""
    original = gpd.GeoDataFrame.to_file
    calls = []

    def flaky(self, *args, **kwargs):
        calls.append(args)
        if kwargs.get("layer") == "doors" or "doors" in str(args[0]):
            raise RuntimeError("disk full (simulated)")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(gpd.GeoDataFrame, "to_file", flaky)
    return calls


def test_write_layers_gpkg_failure_leaves_nothing(tmp_path, monkeypatch):
    calls = failing_to_file(monkeypatch)
    with pytest.raises(RuntimeError, match="simulated"):
        write_layers(tmp_path / "topo.gpkg", sample_layers())
    assert len(calls) == 2
    assert listing(tmp_path) == []


def test_write_layers_gpkg_failure_keeps_old_file(tmp_path, monkeypatch):
    target = tmp_path / "topo.gpkg"
    write_layers(target, {"old": sample_layers()["rooms"]})
    failing_to_file(monkeypatch)
    with pytest.raises(RuntimeError, match="simulated"):
        write_layers(target, sample_layers())
    assert listing(tmp_path) == ["topo.gpkg"]
    assert list_layers(target) == ["old"]


def test_write_layers_shapefile_failure_leaves_nothing(tmp_path, monkeypatch):
    failing_to_file(monkeypatch)
    with pytest.raises(RuntimeError, match="simulated"):
        write_layers(tmp_path / "shapes", sample_layers())
    assert listing(tmp_path) == []
    existing = tmp_path / "existing"
    existing.mkdir()
    with pytest.raises(RuntimeError, match="simulated"):
        write_layers(existing, sample_layers())
    assert listing(existing) == []


def test_write_raster_failure_leaves_nothing(tmp_path, monkeypatch):
    def broken_write(self, *args, **kwargs):
        raise RuntimeError("write failed (simulated)")

    monkeypatch.setattr(rasterio.io.DatasetWriter, "write", broken_write)
    with pytest.raises(RuntimeError, match="simulated"):
        write_raster(tmp_path / "out.tif", PLAN, transform=Affine(1, 0, 0, 0, -1, 4), crs=None)
    assert listing(tmp_path) == []


def test_write_json(tmp_path):
    obj = {"rooms": np.int64(3), "area": np.float32(1.5), "ids": np.arange(3), "path": Path("a/b"),
           "name": "Küche"}
    path = write_json(tmp_path / "summary.json", obj)
    assert json.loads(path.read_text(encoding="utf-8")) == {
        "rooms": 3, "area": 1.5, "ids": [0, 1, 2], "path": "a/b", "name": "Küche"
    }
    with pytest.raises(ArgumentError, match="NaN/infinity to None"):
        write_json(tmp_path / "nan.json", {"x": float("nan")})
    with pytest.raises(ArgumentError, match="cannot write .*obj.json as JSON"):
        write_json(tmp_path / "obj.json", {"x": object()})
    assert listing(tmp_path) == ["summary.json"]



def test_plan_shape_reads_headers_as_read_floorplan_does(tmp_path):
    tif = tmp_path / "plan.tif"
    grey = np.zeros((7, 3), dtype=np.uint8)
    grey[2:5, 1] = 255
    write_test_raster(tif, grey)
    path = tmp_path / "tiny.map"
    path.write_text(MOVINGAI)
    for plan in (tif, path, ros_map(tmp_path)):
        assert tio.plan_shape(plan) == read_floorplan(plan).free.shape
    assert tio.plan_shape(path) == (3, 4)


@pytest.mark.parametrize(
    "text, message",
    [
        ("type octile\nheight 3\nmap\n....\n", r"line 3: the header lacks width"),
        ("type octile\nheight 3\nwidth 4\nhieght 5\nmap\n", r"line 4: expected 'height H', 'width W' or 'map'"),
        ("type octile\nheight 0\nwidth 4\nmap\n", r"height and width must be positive, got 0 x 4"),
    ],
)
def test_plan_shape_is_strict_about_movingai_headers(tmp_path, text, message):
    path = tmp_path / "bad.map"
    path.write_text(text)
    with pytest.raises(FormatError, match=message):
        tio.plan_shape(path)


def test_plan_shape_is_strict_about_ros_yaml(tmp_path):
    with pytest.raises(FormatError, match="'negate' must be 0 or 1"):
        tio.plan_shape(ros_map(tmp_path, negate=2))
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: maps/floor.pgm\norigin: [0, 0, 0]\n")
    with pytest.raises(FormatError, match="bad.yaml lacks the key 'resolution'"):
        tio.plan_shape(bad)
    with pytest.raises(InputFileError, match="names the image .*missing.pgm, which does not exist"):
        tio.plan_shape(ros_map(tmp_path, image="missing.pgm", write_image=False))


def test_write_bytes_atomic(tmp_path):
    target = tmp_path / "map.svg"
    target.write_bytes(b"old")
    assert tio.write_bytes_atomic(target, b"<svg/>", kind="svg") == target
    assert target.read_bytes() == b"<svg/>"
    assert tio.write_bytes_atomic(target, "caf\u00e9\r\n", kind="svg").read_bytes() == b"caf\xc3\xa9\r\n"
    with pytest.raises(ArgumentError, match="data must be bytes or str, got list"):
        tio.write_bytes_atomic(target, [1], kind="svg")
    with pytest.raises(OutputPathError, match="must end in .png"):
        tio.write_bytes_atomic(target, b"x", kind="png")
    with pytest.raises(OutputWriteError, match="map.svg"):  # cannot be encoded: fails as a write, old file kept
        tio.write_bytes_atomic(target, "\ud800", kind="svg")
    assert target.read_bytes() == b"caf\xc3\xa9\r\n"
    assert listing(tmp_path) == ["map.svg"]


def test_write_text_replaces_atomically(tmp_path):
    path = write_text(tmp_path / "report.txt", "first\n")
    assert path.read_text() == "first\n"
    write_text(path, "second\r\nline\n")
    assert path.read_bytes() == b"second\r\nline\n"
    with pytest.raises(ArgumentError, match="text must be a str"):
        write_text(path, b"bytes")
    assert listing(tmp_path) == ["report.txt"]


def test_atomic_output_failure_keeps_old_content(tmp_path):
    target = tmp_path / "preview.png"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError, match="midway"):
        with tio.atomic_output(target, "png") as tmp:
            assert tmp.name == "preview.png" and tmp.parent != tmp_path
            tmp.write_bytes(b"half")
            raise RuntimeError("midway")
    assert target.read_bytes() == b"old"
    assert listing(tmp_path) == ["preview.png"]
    with tio.atomic_output(target, "png") as tmp:
        tmp.write_bytes(b"new")
    assert target.read_bytes() == b"new"
    assert listing(tmp_path) == ["preview.png"]
    with pytest.raises(OutputPathError, match="must end in .png"):
        tio.atomic_output(tmp_path / "x.jpg", "png")


def test_write_png_roundtrip(tmp_path):
    rgb = np.zeros((2, 3, 3), np.uint8)
    rgb[0, 0] = (255, 255, 255)
    path = write_png(tmp_path / "p.png", rgb)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotGeoreferencedWarning)
        with rasterio.open(path) as ds:
            assert ds.count == 3 and ds.shape == (2, 3)
            np.testing.assert_array_equal(ds.read().transpose(1, 2, 0), rgb)
    mask = np.array([[True, False]])
    path = write_png(tmp_path / "m.png", mask)
    fp = read_floorplan(path)
    np.testing.assert_array_equal(fp.free, mask)
    with pytest.raises(ArgumentError, match="uint8 or bool"):
        write_png(tmp_path / "f.png", np.zeros((2, 2)))
    assert listing(tmp_path) == ["m.png", "p.png"]


# ---------------------------------------------------------------------------
# memory_check
# ---------------------------------------------------------------------------


def test_memory_check_env_limit(monkeypatch):
    monkeypatch.setenv("INDOORTOPO_MEMORY_LIMIT", str(3 * 2**30))
    memory_check((1000, 1000), 40, what="small job")
    with pytest.raises(MemoryLimitError, match=r"big job needs about 37\.3 GiB .* 3\.0 GiB available; crop or downsample"):
        memory_check((100_000, 10_000), 40, what="big job")
    with pytest.raises(MemoryError):  # the builtin it also derives from
        memory_check((100_000, 10_000), 40, what="big job")
    monkeypatch.setenv("INDOORTOPO_MEMORY_LIMIT", "lots")
    with pytest.raises(ArgumentError, match="INDOORTOPO_MEMORY_LIMIT='lots' is not a number of bytes"):
        memory_check((1, 1), 1, what="x")


def test_memory_check_real_machine(monkeypatch):
    monkeypatch.delenv("INDOORTOPO_MEMORY_LIMIT", raising=False)
    memory_check((100, 100), 40, what="tiny job")  # passes on any machine
    available = tio.available_memory()
    assert available is None or available > 0
    if available is not None:
        with pytest.raises(MemoryLimitError, match="huge job needs about"):
            memory_check((available, 2), 1, what="huge job")
    with pytest.raises(ArgumentError, match="memory_check"):
        memory_check(("a", 2), 1, what="x")


# ---------------------------------------------------------------------------
# Shared benchmark data (skipped when ../shared/data is absent)
# ---------------------------------------------------------------------------

needs_shared = pytest.mark.skipif(
    not SHARED_DATA.is_dir(), reason=f"shared benchmark data not found at {SHARED_DATA}"
)


@needs_shared
@pytest.mark.data
@pytest.mark.parametrize(
    "name, shape, mode",
    [
        ("rooms/ipa/lab_a_scan.png", (708, 824), "grey + alpha"),
        ("rooms/ipa/office_a.png", (685, 1194), "RGBA"),
        ("rooms/ipa/Freiburg101_scan_furnitures.png", (800, 1344), "RGB"),
        ("rooms/ipa/lab_ipa.png", (768, 864), "grey"),
        ("paths/movingai/8room_000.map", (512, 512), "Moving AI"),
    ],
)
def test_shared_data(name, shape, mode):
    path = SHARED_DATA / name
    if not path.is_file():
        pytest.skip(f"{path} is not in the shared data")
    fp = read_floorplan(path)
    assert fp.shape == shape
    assert mode in fp.source
    assert 0.05 < fp.free.mean() < 0.95
    assert fp.free.flags.c_contiguous and fp.free.dtype == np.bool_


def test_metres_per_pixel_knows_when_units_are_metres():
    from affine import Affine
    from indoortopo.io import floorplan_from_array
    free = np.ones((4, 4), bool)
    assert floorplan_from_array(free).metres_per_pixel is None  # pixel units
    assert floorplan_from_array(free, pixel_size=0.05).metres_per_pixel == pytest.approx(0.05)
    utm = floorplan_from_array(free, transform=Affine(0.1, 0, 4e5, 0, -0.1, 5e6), crs="EPSG:25832")
    assert utm.metres_per_pixel == pytest.approx(0.1)
    feet = floorplan_from_array(free, transform=Affine(1, 0, 0, 0, -1, 0), crs="EPSG:2263")  # US ft
    assert feet.metres_per_pixel == pytest.approx(0.3048, rel=1e-4)
    geo = floorplan_from_array(free, transform=Affine(1e-6, 0, 7, 0, -1e-6, 48), crs="EPSG:4326")
    assert geo.metres_per_pixel is None


def test_report_and_model_output_kinds(tmp_path):
    for kind, good, bad in (("html", "r.html", "r.txt"), ("svg", "m.svg", "m.png"),
                            ("pdf", "m.pdf", "m.png"), ("model", "m.joblib", "m.pkl")):
        assert check_output_path(tmp_path / good, kind) == tmp_path / good
        with pytest.raises(OutputPathError, match="must end in"):
            check_output_path(tmp_path / bad, kind)


# ---------------------------------------------------------------------------
# Reading vector layers, tables, JSON; checksums
# ---------------------------------------------------------------------------


def garbage(path):
    path.write_bytes(b"\x00\x01 this is not a vector file \xff\xfe")
    return path


def test_existing_path(tmp_path):
    assert tio.existing_path(str(tmp_path), "folder") == tmp_path
    with pytest.raises(InputFileError, match=r"events file .*nope.gpkg does not exist; make it$"):
        tio.existing_path(tmp_path / "nope.gpkg", "events file", hint="; make it")
    with pytest.raises(ArgumentError, match="room layer must be a path .*got 3"):
        tio.existing_path(3, "room layer")


def test_list_and_choose_layers(tmp_path):
    path = write_layers(tmp_path / "topo.gpkg", sample_layers())[0]
    names = tio.list_layers(path)
    assert sorted(names) == ["doors", "rooms"]
    choose = dict(preferred="rooms", what="room layer", option="layer=...")
    assert tio.choose_layer(path, names, **choose) == "rooms"
    assert tio.choose_layer(path, names, "doors", **choose) == "doors"
    assert tio.choose_layer(path, ["only"], **choose) == "only"
    with pytest.raises(ArgumentError, match=r"has no layer 'hall'; its layers are doors, rooms"):
        tio.choose_layer(path, ["doors", "rooms"], "hall", **choose)
    with pytest.raises(ArgumentError, match=r"has the layers a, b; choose the room layer \(layer=\.\.\.\)"):
        tio.choose_layer(path, ["a", "b"], **choose)
    with pytest.raises(InputFileError, match="vector file .*nope.gpkg does not exist"):
        tio.list_layers(tmp_path / "nope.gpkg")
    with pytest.raises(FormatError, match="cannot read the room layer .*bad.gpkg: "):
        tio.list_layers(garbage(tmp_path / "bad.gpkg"), what="the room layer")


def test_read_vector_roundtrip(tmp_path):
    gpkg = write_layers(tmp_path / "topo.gpkg", sample_layers())[0]
    rooms = tio.read_vector(gpkg, layer="rooms", what="room layer")
    assert isinstance(rooms, gpd.GeoDataFrame) and sorted(rooms["room_id"]) == [1, 2]
    assert rooms.crs.to_epsg() == 25832
    shp = write_layers(tmp_path / "shapes", sample_layers())[0]
    assert tio.read_vector(shp)["room_id"].tolist() == [1, 2]
    # geometry types are the caller's to check: lines come back as lines
    assert set(tio.read_vector(gpkg, layer="doors").geom_type) == {"LineString"}


def test_read_vector_bad_input(tmp_path):
    gpkg = write_layers(tmp_path / "topo.gpkg", sample_layers())[0]
    with pytest.raises(InputFileError, match="events .*nope.gpkg does not exist"):
        tio.read_vector(tmp_path / "nope.gpkg", what="events")
    with pytest.raises(FormatError, match=r"cannot read events .*bad.gpkg: "):
        tio.read_vector(garbage(tmp_path / "bad.gpkg"), what="events")
    with pytest.raises(FormatError, match=r"cannot read room layer .*topo.gpkg \(layer 'hall'\): "):
        tio.read_vector(gpkg, layer="hall", what="room layer")
    assert listing(tmp_path) == ["bad.gpkg", "topo.gpkg"]


def test_read_vector_table_without_geometry(tmp_path):
    (tmp_path / "t.csv").write_text("x,y,n\n1,2,3\n", encoding="utf-8")
    table = tio.read_vector(tmp_path / "t.csv")
    assert table["n"].astype(int).tolist() == [3]
    # no usable geometry: pyogrio gives a DataFrame, fiona a GeoDataFrame of None
    assert not isinstance(table, gpd.GeoDataFrame) or table.geometry.isna().all()


def test_read_table(tmp_path):
    (tmp_path / "a.csv").write_text("ap_1;ap_2;x\n-40;-70;1.5\n-50;100;2\n", encoding="utf-8")
    table = tio.read_table(tmp_path / "a.csv", what="fingerprint table")
    assert list(table.columns) == ["ap_1", "ap_2", "x"] and table["x"].tolist() == [1.5, 2.0]
    with pytest.raises(InputFileError, match="fingerprint table .*nope.csv does not exist"):
        tio.read_table(tmp_path / "nope.csv", what="fingerprint table")
    (tmp_path / "empty.csv").write_bytes(b"")
    with pytest.raises(FormatError, match=r"cannot read table .*empty.csv as CSV: "):
        tio.read_table(tmp_path / "empty.csv")


def test_read_json(tmp_path):
    path = write_json(tmp_path / "rec.json", {"plan": "B0_1", "rooms": np.int64(3), "name": "Küche"})
    assert tio.read_json(path) == {"plan": "B0_1", "rooms": 3, "name": "Küche"}
    with pytest.raises(InputFileError, match="batch record .*nope.json does not exist"):
        tio.read_json(tmp_path / "nope.json", what="batch record")
    (tmp_path / "half.json").write_text('{"plan": "B0', encoding="utf-8")
    with pytest.raises(FormatError, match=r"cannot read JSON file .*half.json as JSON: "):
        tio.read_json(tmp_path / "half.json")
    (tmp_path / "latin.json").write_bytes('{"name": "Küche"}'.encode("latin-1"))
    with pytest.raises(FormatError, match="as JSON: .*codec can't decode"):
        tio.read_json(tmp_path / "latin.json")
    with pytest.raises(FormatError, match="as JSON"):
        tio.read_json(tmp_path)  # a folder


def test_checksums(tmp_path):
    import hashlib

    data = os.urandom(3 << 19)  # 1.5 MiB: more than one block
    (tmp_path / "a.bin").write_bytes(data)
    assert tio.file_checksum(tmp_path / "a.bin") == hashlib.sha256(data).hexdigest()
    assert tio.dataset_checksum(tmp_path / "a.bin") == tio.file_checksum(tmp_path / "a.bin")
    with pytest.raises(InputFileError, match="does not exist"):
        tio.file_checksum(tmp_path / "nope.bin")
    shp = write_layers(tmp_path / "shapes", sample_layers())[0]
    before = tio.dataset_checksum(shp)
    assert before != tio.file_checksum(shp)  # the .dbf, .shx and .prj count too
    layers = sample_layers()
    layers["rooms"]["area_m2"] = [5.0, 6.0]  # attributes only: the .shp stays the same
    write_layers(tmp_path / "shapes", layers)
    assert tio.dataset_checksum(shp) != before
    assert len(tio.dataset_checksum(tmp_path / "shapes")) == 64


def gpkg_table(path, name):
    import sqlite3

    con = sqlite3.connect(str(path))
    try:
        rows = con.execute(f'SELECT * FROM "{name}" ORDER BY fid').fetchall()
        meta = con.execute("SELECT data_type, description FROM gpkg_contents WHERE table_name = ?",
                           (name,)).fetchone()
        types = [r[2] for r in con.execute(f'PRAGMA table_info("{name}")')]
    finally:
        con.close()
    return rows, meta, types


def test_write_layers_with_attribute_table(tmp_path):
    import pandas as pd

    table = pd.DataFrame({"plan": ["a", "b"], "rooms": [3, 4], "area": [1.5, float("nan")],
                          "ok": [True, False], "note": [None, "x"]})
    out = write_layers(tmp_path / "p.gpkg", sample_layers(), tables={"summary": table},
                       descriptions={"summary": "one row per plan"})
    assert out == [tmp_path / "p.gpkg"] and listing(tmp_path) == ["p.gpkg"]
    rows, meta, types = gpkg_table(out[0], "summary")
    assert rows == [(1, "a", 3, 1.5, 1, None), (2, "b", 4, None, 0, "x")]
    assert meta == ("attributes", "one row per plan")
    assert types == ["INTEGER", "TEXT", "INTEGER", "REAL", "INTEGER", "TEXT"]
    assert sorted(list_layers(out[0])) == ["doors", "rooms", "summary"]
    assert len(tio.read_vector(out[0], layer="rooms")) == 2


def test_write_layers_bad_tables_leave_nothing(tmp_path):
    import pandas as pd

    table = pd.DataFrame({"n": [1]})
    cases = [
        (tmp_path / "shapes", {"t": table}, None, OutputPathError, "attribute tables need a GeoPackage"),
        (tmp_path / "a.gpkg", {"rooms": table}, None, ArgumentError, "name of a layer and of a table"),
        (tmp_path / "a.gpkg", {"a b": table}, None, ArgumentError, "table name 'a b'"),
        (tmp_path / "a.gpkg", {"t": [1, 2]}, None, ArgumentError, "must be a pandas.DataFrame"),
        (tmp_path / "a.gpkg", {"t": sample_layers()["rooms"]}, None, ArgumentError, "without geometry"),
        (tmp_path / "a.gpkg", {"t": pd.DataFrame({'a"b': [1]})}, None, ArgumentError, "column names"),
        (tmp_path / "a.gpkg", {"t": pd.DataFrame({"fid": [1]})}, None, ArgumentError, "not 'fid'"),
        (tmp_path / "a.gpkg", {"t": table}, {"u": "x"}, ArgumentError, "one of tables"),
        (tmp_path / "a.gpkg", None, {"u": "x"}, ArgumentError, "pass tables= too"),
        # a value sqlite cannot store fails while writing: nothing is left behind
        (tmp_path / "a.gpkg", {"t": pd.DataFrame({"v": [[1, 2]]})}, None, ArgumentError,
         r"cannot write the table 't' to .*a.gpkg"),
    ]
    for path, tables, descriptions, error, match in cases:
        with pytest.raises(error, match=match):
            write_layers(path, sample_layers(), tables=tables, descriptions=descriptions)
        assert listing(tmp_path) == []


def test_write_layers_table_failure_keeps_old_file(tmp_path):
    import pandas as pd

    target = write_layers(tmp_path / "p.gpkg", {"old": sample_layers()["rooms"]})[0]
    with pytest.raises(ArgumentError, match="cannot write the table"):
        write_layers(target, sample_layers(), tables={"t": pd.DataFrame({"v": [{"a": 1}]})})
    assert listing(tmp_path) == ["p.gpkg"] and list_layers(target) == ["old"]
