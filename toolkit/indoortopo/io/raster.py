"""Raster writers: GeoTIFF (:func:`write_raster`) and PNG images (:func:`write_png`), written atomically."""

import warnings

import numpy as np
import rasterio
from affine import Affine
from rasterio.crs import CRS
from rasterio.errors import NotGeoreferencedWarning

from ..errors import ArgumentError
from .atomic import atomic_path
from .floorplan import _check_transform, _normalise_crs
from .outputs import check_output_path


_RASTER_DTYPES = {np.dtype(t) for t in (np.uint8, np.uint16, np.int16, np.uint32, np.int32, np.float32, np.float64)}


def _raster_array(array):
    arr = np.asarray(array)
    if arr.ndim == 2:
        arr = arr[np.newaxis]
    elif arr.ndim != 3:
        raise ArgumentError(f"array must be (rows, cols) or (bands, rows, cols), got shape {arr.shape}")
    if 0 in arr.shape:
        raise ArgumentError(f"array is empty (shape {arr.shape})")
    dt = arr.dtype
    if dt == np.bool_:
        arr = arr.astype(np.uint8)
    elif dt == np.int8:
        arr = arr.astype(np.int16)
    elif dt == np.float16:
        arr = arr.astype(np.float32)
    elif dt in (np.int64, np.uint64):
        target = np.int32 if dt == np.int64 else np.uint32
        info = np.iinfo(target)
        if arr.size and (arr.min() < info.min or arr.max() > info.max):
            raise ArgumentError(
                f"array has {dt} values outside the {np.dtype(target)} range; GeoTIFF output "
                "supports up to 32-bit integers: rescale or cast to float64"
            )
        arr = arr.astype(target)
    elif dt not in _RASTER_DTYPES:
        raise ArgumentError(f"array has dtype {dt}, which cannot be written to GeoTIFF")
    return arr


def write_raster(path, array, *, transform, crs, nodata=None):
    """Write a GeoTIFF (deflate-compressed, tiled) atomically.

    Parameters
    ----------
    path : str or os.PathLike
        ``.tif`` or ``.tiff`` file.
    array : array_like, shape (rows, cols) or (bands, rows, cols)
        Values; the dtype is kept (uint8, uint16, int16, uint32, int32,
        float32, float64).  bool is written as uint8, int8 as int16, float16
        as float32, int64/uint64 as 32-bit when the values fit.
    transform : affine.Affine or None
        Pixel corner to map transform; None or identity writes no
        georeferencing.
    crs : str or None
        WKT, ``"EPSG:nnnn"`` or None.
    nodata : float, optional
        Nodata value stored in the file.

    Returns
    -------
    pathlib.Path
    """
    p = check_output_path(path, "raster")
    arr = _raster_array(array)
    if transform is None:
        transform = Affine.identity()
    transform = _check_transform(transform)
    crs_wkt = _normalise_crs(crs)
    if nodata is not None:
        if isinstance(nodata, bool) or not isinstance(nodata, (int, float, np.integer, np.floating)):
            raise ArgumentError(f"nodata must be a number or None, got {nodata!r}")
        if np.issubdtype(arr.dtype, np.integer):
            info = np.iinfo(arr.dtype)
            if not (float(nodata).is_integer() and info.min <= nodata <= info.max):
                raise ArgumentError(f"nodata={nodata!r} does not fit the {arr.dtype} values")
    bands, rows, cols = arr.shape
    profile = dict(
        driver="GTiff",
        width=cols,
        height=rows,
        count=bands,
        dtype=arr.dtype.name,
        compress="deflate",
        predictor=3 if np.issubdtype(arr.dtype, np.floating) else 2,
        tiled=True,
        blockxsize=256,
        blockysize=256,
        BIGTIFF="IF_SAFER",
    )
    if not transform.is_identity:
        profile["transform"] = transform
    if crs_wkt is not None:
        profile["crs"] = CRS.from_wkt(crs_wkt)
    if nodata is not None:
        profile["nodata"] = nodata
    with atomic_path(p) as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore", NotGeoreferencedWarning)
        with rasterio.open(tmp, "w", **profile) as ds:
            ds.write(arr)
    return p


def write_png(path, image):
    """Write an 8-bit PNG atomically (for previews; no georeferencing).

    Parameters
    ----------
    path : str or os.PathLike
        ``.png`` file.
    image : array_like, shape (rows, cols) or (rows, cols, 3 or 4)
        uint8 grey, RGB or RGBA (channels last), or bool (written 0/255).

    Returns
    -------
    pathlib.Path
    """
    p = check_output_path(path, "png")
    img = np.asarray(image)
    if img.dtype == np.bool_:
        img = img.astype(np.uint8) * 255
    if img.dtype != np.uint8:
        raise ArgumentError(f"image must be uint8 or bool, got {img.dtype}")
    if img.ndim == 2:
        bands = img[np.newaxis]
    elif img.ndim == 3 and img.shape[2] in (3, 4):
        bands = np.ascontiguousarray(np.moveaxis(img, 2, 0))
    else:
        raise ArgumentError(f"image must be (rows, cols) or (rows, cols, 3|4), got shape {img.shape}")
    if 0 in bands.shape:
        raise ArgumentError(f"image is empty (shape {img.shape})")
    with atomic_path(p) as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore", NotGeoreferencedWarning)
        with rasterio.open(
            tmp, "w", driver="PNG", width=bands.shape[2], height=bands.shape[1],
            count=bands.shape[0], dtype="uint8",
        ) as ds:
            ds.write(bands)
    return p
