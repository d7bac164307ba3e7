"""Reading floorplans and writing results: the only module that touches files.

A floorplan is a boolean raster, ``True`` = walkable (free), in (row, col)
order, with an affine ``transform`` (rasterio convention: ``transform * (col,
row)`` is the map position of the pixel's upper-left corner) and a ``crs``
(WKT string, or ``None`` for a local frame or pixel units).

Inputs read by :func:`read_floorplan`:

* any raster GDAL reads (GeoTIFF first of all), keeping CRS and transform;
* PNG, JPEG, BMP, GIF, PGM, with an optional world file (``.pgw``, ``.pngw``,
  ``.jgw``, ``.bpw``, ``.gfw``, ``.wld``, ``.tfw``, ...);
* ROS ``map_server`` YAML files (the image they name, with ROS semantics);
* Moving AI ``.map`` grids (``type octile``).

Other inputs are read as they are, for the caller to check: vector layers
(:func:`read_vector`, :func:`list_layers`, :func:`choose_layer`), CSV tables
(:func:`read_table`) and JSON (:func:`read_json`); :func:`file_checksum` and
:func:`dataset_checksum` hash files for provenance.

Writers (:func:`write_raster`, :func:`write_layers`, :func:`write_json`,
:func:`write_text`, :func:`write_png`, :func:`atomic_output`) validate the
output path first (:func:`check_output_path`) and are atomic: they write into
a hidden temporary folder beside the destination and move the finished file
into place, so a failure leaves nothing behind and never a half-written file.
Inside :func:`output_set` the outputs of several writers are committed as one
unit (journaled renames at the end of the block); :func:`check_output_set`
refuses an output that is an input or another output, before any work.
Writing a GeoPackage that exists replaces only the layers written and keeps
every other layer (like ``ogr2ogr -update``).  See :mod:`indoortopo._atomic`.
"""

import glob
import hashlib
import json
import math
import os
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine
from rasterio.crs import CRS
from rasterio.enums import ColorInterp, MaskFlags
from rasterio.errors import CRSError, NotGeoreferencedWarning, RasterioError, RasterioIOError

from ._atomic import atomic_files, atomic_folder, atomic_path, output_set, same_file, tidy, write_errors
from .errors import (
    ArgumentError,
    BandError,
    FloorplanError,
    FormatError,
    InputFileError,
    MemoryLimitError,
    OutputPathError,
)

__all__ = [
    "Floorplan",
    "floorplan_from_array",
    "with_crs",
    "read_floorplan",
    "existing_path",
    "list_layers",
    "choose_layer",
    "read_vector",
    "read_table",
    "read_json",
    "read_yaml",
    "short_repr",
    "finite_number",
    "file_checksum",
    "dataset_checksum",
    "check_output_path",
    "vector_driver",
    "write_raster",
    "write_layers",
    "write_json",
    "write_text",
    "write_graph",
    "write_png",
    "atomic_output",
    "output_set",
    "check_output_set",
    "recover_outputs",
    "memory_check",
    "READ_BYTES_PER_PIXEL",
    "MEMORY_LIMIT_ENV",
    "YAML_MAX_BYTES",
    "YAML_MAX_NODES",
]

#: Working memory per pixel assumed by :func:`read_floorplan` (bytes).
READ_BYTES_PER_PIXEL = 40

#: Environment variable that overrides the available memory (bytes).
MEMORY_LIMIT_ENV = "INDOORTOPO_MEMORY_LIMIT"

# rasterio 1.3's RasterioIOError does not derive from RasterioError.
_RASTERIO_ERRORS = (RasterioError, RasterioIOError)


def _pixels_error(path, exc):
    """FormatError for a raster whose header opens but whose pixels cannot be read.

    rasterio says only "Read failed. See previous exception for details."; GDAL's
    own message is the exception's cause.  The header was read, so the pixel data
    is cut short or damaged: say so.
    """
    cause = exc.__cause__ or exc.__context__
    detail = str(cause) if cause is not None and str(cause) else str(exc)
    return FormatError(f"cannot read the pixels of {path}: the file is truncated or corrupt "
                       f"(GDAL: {detail}); copy or export it again")

_SUPPORTED_INPUTS = (
    "GeoTIFF or any other raster GDAL reads, PNG/JPEG/BMP/GIF/PGM (optionally with "
    "a world file), ROS map_server .yaml, Moving AI .map"
)

_OUTPUT_SUFFIXES = {
    "vector": (".gpkg", ".shp"),
    "raster": (".tif", ".tiff"),
    "json": (".json",),
    "text": (".txt", ".csv", ".md"),
    "png": (".png",),
    "graph": (".json", ".graphml"),
    "html": (".html", ".htm"),
    "svg": (".svg",),
    "pdf": (".pdf",),
    "model": (".joblib",),
}

# Sidecar files that describe a shapefile's content and would be stale (wrong
# CRS, encoding or spatial index) beside a rewritten one.
_SHAPEFILE_SIDECARS = (".shp", ".shx", ".dbf", ".prj", ".cpg", ".qix", ".sbn", ".sbx")

_LAYER_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_-]*$")

# Default free threshold for 8-bit grey; 16-bit data scale it to 250/255 of
# the dtype maximum (65535 * 250 / 255 = 64250 exactly).
_DEFAULT_THRESHOLD = {np.dtype(np.uint8): 250, np.dtype(np.uint16): 64250}

_MOVINGAI_FREE = b".GS"


# ---------------------------------------------------------------------------
# Floorplan
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Floorplan:
    """A walkable-space raster with its georeferencing.

    Parameters
    ----------
    free : numpy.ndarray of bool, shape (rows, cols)
        ``True`` where a person can walk.  Stored C-contiguous.
    transform : affine.Affine
        Pixel corner ``(col, row)`` to map ``(x, y)`` (rasterio convention).
        The identity means pixel units with y pointing down.
    crs : str or None
        Coordinate reference system as WKT, or ``None`` (local metric frame
        or pixel units).
    source : str
        One line saying where the plan came from and how it was read.
    unknown : numpy.ndarray of bool, shape (rows, cols), or None
        ``True`` where an occupancy grid (a robot's scan) has not observed
        the space: neither wall nor floor.  Unknown pixels are never free
        (they are blocked for the pyramid).  None (the default) for a plan
        that is only walkable / blocked; :func:`read_floorplan` fills it
        from a ROS YAML's thresholds or the grey of unknown space.

    Notes
    -----
    Instances compare by identity (``eq=False``) because comparing arrays
    element-wise has no single truth value.  Build them with
    :func:`floorplan_from_array` or :func:`read_floorplan`.

    Examples
    --------
    >>> import numpy as np
    >>> fp = Floorplan(np.ones((2, 3), bool), Affine(0.5, 0, 0, 0, -0.5, 1), None, "demo")
    >>> fp.shape, fp.pixel_size, fp.free_area, fp.georeferenced
    ((2, 3), (0.5, 0.5), 1.5, True)
    """

    free: np.ndarray
    transform: Affine
    crs: "str | None"
    source: str
    unknown: "np.ndarray | None" = None

    def __post_init__(self):
        free = self.free
        if not isinstance(free, np.ndarray) or free.dtype != np.bool_ or free.ndim != 2:
            desc = (
                f"{free.dtype} array of shape {free.shape}"
                if isinstance(free, np.ndarray)
                else type(free).__name__
            )
            raise FloorplanError(
                f"Floorplan.free must be a 2-D bool array, got {desc}; "
                "use floorplan_from_array() to convert images or masks"
            )
        if not free.flags.c_contiguous:
            object.__setattr__(self, "free", np.ascontiguousarray(free))
        if not isinstance(self.transform, Affine):
            raise ArgumentError(
                f"Floorplan.transform must be an affine.Affine, got {type(self.transform).__name__}"
            )
        if self.crs is not None and not isinstance(self.crs, str):
            raise ArgumentError(
                f"Floorplan.crs must be a WKT string or None, got {type(self.crs).__name__}"
            )
        if not isinstance(self.source, str):
            raise ArgumentError(f"Floorplan.source must be a str, got {type(self.source).__name__}")
        unknown = self.unknown
        if unknown is not None:
            if not isinstance(unknown, np.ndarray) or unknown.dtype != np.bool_ or unknown.shape != free.shape:
                desc = f"{unknown.dtype} array of shape {unknown.shape}" if isinstance(unknown, np.ndarray) \
                    else type(unknown).__name__
                raise FloorplanError(
                    f"Floorplan.unknown must be None or a bool array of the plan's shape {free.shape}, "
                    f"got {desc}"
                )
            if (unknown & free).any():
                raise FloorplanError(
                    "Floorplan.unknown overlaps Floorplan.free: a pixel cannot be both walkable and "
                    "unobserved; pass free & ~unknown"
                )
            if not unknown.flags.c_contiguous:
                object.__setattr__(self, "unknown", np.ascontiguousarray(unknown))

    @property
    def shape(self):
        """(rows, cols) of the raster."""
        return self.free.shape

    @property
    def pixel_size(self):
        """(width, height) of one pixel in map units (lengths of the column and row vectors)."""
        t = self.transform
        return (math.hypot(t.a, t.d), math.hypot(t.b, t.e))

    @property
    def metres_per_pixel(self):
        """Mean pixel side in metres, or None when the plan's units are not metres.

        Metres are known for a projected CRS in metres (or feet, converted),
        and for a plan without CRS whose transform scales pixels (a local
        metric frame from ``pixel_size`` or a ROS map).  Geographic CRSs and
        pure pixel units give None.
        """
        w, h = self.pixel_size
        if self.crs is None:
            return None if self.transform.is_identity else 0.5 * (w + h)
        import pyproj

        crs = pyproj.CRS.from_wkt(self.crs)
        if not crs.is_projected or not crs.axis_info:
            return None
        factor = crs.axis_info[0].unit_conversion_factor
        return 0.5 * (w + h) * factor if factor else None

    @property
    def georeferenced(self):
        """True if the plan has a CRS or a non-identity transform (map units, not pixels)."""
        return self.crs is not None or not self.transform.is_identity

    @property
    def free_area(self):
        """Walkable area in map units squared (pixel units if not georeferenced)."""
        return float(np.count_nonzero(self.free)) * abs(self.transform.determinant)

    def __repr__(self):
        if self.crs is None:
            crs = "None"
        else:
            try:
                epsg = CRS.from_wkt(self.crs).to_epsg()
            except CRSError:
                epsg = None
            crs = f"EPSG:{epsg}" if epsg else "WKT"
        w, h = self.pixel_size
        return (
            f"Floorplan(shape={self.shape}, pixel_size=({w:g}, {h:g}), crs={crs}, "
            f"free={np.count_nonzero(self.free)} px, source={self.source!r})"
        )


# ---------------------------------------------------------------------------
# Argument helpers
# ---------------------------------------------------------------------------


def _check_pixel_size(pixel_size):
    if pixel_size is None:
        return None
    if isinstance(pixel_size, bool) or not isinstance(pixel_size, (int, float, np.integer, np.floating)):
        raise ArgumentError(
            f"pixel_size must be a positive number (map units per pixel), got {pixel_size!r}"
        )
    value = float(pixel_size)
    if not math.isfinite(value) or value <= 0:
        raise ArgumentError(
            f"pixel_size must be a positive number (map units per pixel), got {pixel_size!r}"
        )
    return value


def _check_threshold(free_threshold):
    if free_threshold is None:
        return None
    if isinstance(free_threshold, bool) or not isinstance(
        free_threshold, (int, float, np.integer, np.floating)
    ):
        raise ArgumentError(f"free_threshold must be a number, got {free_threshold!r}")
    if not math.isfinite(float(free_threshold)):
        raise ArgumentError(f"free_threshold must be finite, got {free_threshold!r}")
    return free_threshold


def _check_invert(invert):
    if not isinstance(invert, (bool, np.bool_)):
        raise ArgumentError(f"invert must be True or False, got {invert!r}")
    return bool(invert)


def _local_transform(rows, pixel_size):
    """Transform of an ungeoreferenced grid with square pixels of ``pixel_size``.

    y points up and the origin is the lower-left corner of the grid, as in a
    local metric frame: pixel corner (col, row) -> (col * s, (rows - row) * s).
    """
    return Affine(pixel_size, 0.0, 0.0, 0.0, -pixel_size, rows * pixel_size)


def _normalise_crs(crs, name="crs"):
    """Return ``crs`` as WKT (str) or None; accept anything rasterio's CRS accepts."""
    if crs is None:
        return None
    if isinstance(crs, CRS):
        return crs.to_wkt() if crs else None
    try:
        parsed = CRS.from_user_input(crs)
    except (CRSError, TypeError, ValueError) as exc:
        raise ArgumentError(
            f"{name}={crs!r} is not a coordinate reference system ({exc}); "
            "pass WKT, 'EPSG:nnnn' or None"
        ) from None
    return parsed.to_wkt() if parsed else None


def _check_transform(transform, name="transform"):
    if not isinstance(transform, Affine):
        raise ArgumentError(
            f"{name} must be an affine.Affine (rasterio convention), got {type(transform).__name__}; "
            "build one with affine.Affine(a, b, c, d, e, f) or Affine.from_gdal(...)"
        )
    if transform.determinant == 0 or not all(math.isfinite(v) for v in transform[:6]):
        raise ArgumentError(f"{name} {tuple(transform[:6])} is degenerate (zero or non-finite scale)")
    return transform


# ---------------------------------------------------------------------------
# Binarisation
# ---------------------------------------------------------------------------


def _luma(r, g, b):
    """ITU-R 601 luma 0.299 R + 0.587 G + 0.114 B.

    Integer data are computed exactly in integers and rounded to the nearest
    value (so a grey pixel R = G = B = v gives exactly v, as in PIL and
    OpenCV) and returned in the input dtype when it is uint8 or uint16.
    """
    dtype = np.result_type(r, g, b)
    if np.issubdtype(dtype, np.integer):
        acc_type = np.uint32 if dtype in (np.uint8, np.uint16) else np.int64
        acc = r.astype(acc_type) * 299
        acc += g.astype(acc_type) * 587
        acc += b.astype(acc_type) * 114
        acc += 500
        acc //= 1000
        return acc.astype(dtype) if dtype in (np.uint8, np.uint16) else acc
    return 0.299 * r + 0.587 * g + 0.114 * b


def _threshold(grey, free_threshold, *, name, error):
    """Return (free mask, description) for grey values.

    Raises ``error`` (an exception class) when there is no default threshold.
    """
    if free_threshold is not None:
        values = grey.view(np.uint8) if grey.dtype == np.bool_ else grey
        return values >= free_threshold, _threshold_desc(free_threshold)
    if grey.dtype == np.bool_:
        return grey.copy(), "boolean, True = free"
    if np.issubdtype(grey.dtype, np.floating):
        raise error(
            f"{name} is a floating-point raster (e.g. a DEM); pass free_threshold= "
            "if it really is a floorplan"
        )
    if not np.issubdtype(grey.dtype, np.integer):
        raise error(f"{name} has {grey.dtype} values, which cannot be a floorplan")
    if grey.size and int(grey.min()) >= 0 and int(grey.max()) <= 1:
        return grey != 0, "0/1 mask, nonzero = free"
    default = _DEFAULT_THRESHOLD.get(grey.dtype)
    if default is None:
        raise error(
            f"{name} has {grey.dtype} values and there is no default threshold for them; "
            "pass free_threshold= (pixels with grey >= it are free)"
        )
    return grey >= default, _threshold_desc(default)


def _threshold_desc(value):
    return f"free_threshold={value:g}"


def _finish(free, valid, invert, *, name, threshold_desc, allow_all_free):
    """Apply invert and the validity mask, check the result is a usable plan."""
    if invert:
        np.logical_not(free, out=free)
    if valid is not None:
        free &= valid
    free = np.ascontiguousarray(free, dtype=bool)
    if not free.any():
        raise FloorplanError(
            f"{name} has no free pixel with {threshold_desc}; check the threshold"
            + (" or invert=False" if invert else " or invert=True")
        )
    if not allow_all_free and free.all():
        raise FloorplanError(
            f"{name}: every pixel is free with {threshold_desc}; "
            + ("try invert=False" if invert else "try invert=True (dark floor on light walls?)")
            + ", raise free_threshold=, or the image has no walls"
        )
    return free


def with_crs(plan, crs, *, option="crs"):
    """The plan with ``crs``, for a plan read without one (a world file but no ``.prj``).

    Parameters
    ----------
    plan : Floorplan
        A georeferenced plan (world file or pixel size); not modified.
    crs : str
        A projected CRS (``"EPSG:25832"``, WKT...).
    option : str
        How the user gave it, for the messages (``"--crs"``, ``"CRS"``).

    Returns
    -------
    Floorplan
        ``plan`` itself when it already has this CRS, else a copy with it.

    Raises
    ------
    ArgumentError
        Not a CRS, a geographic CRS, a plan in another CRS, or a plan in
        pixel units.

    Examples
    --------
    >>> fp = floorplan_from_array(np.ones((2, 2), bool), pixel_size=0.5)
    >>> with_crs(fp, "EPSG:25832").crs.startswith("PROJCS")
    True
    """
    import dataclasses

    try:
        given = CRS.from_user_input(crs)
    except (CRSError, TypeError, ValueError) as exc:
        raise ArgumentError(f"{option} {crs}: not a coordinate reference system ({exc}); give "
                            f"e.g. {option} EPSG:25832") from None
    if given.is_geographic:
        raise ArgumentError(f"{option} {crs} is geographic (degrees); a floorplan needs a "
                            "projected CRS in metres, e.g. the building's UTM zone (EPSG:25832)")
    if plan.crs is not None:
        have = CRS.from_user_input(plan.crs)
        if have == given:
            return plan
        raise ArgumentError(f"the plan already has a CRS ({have.to_string()}); {option} is for "
                            "plans without one: leave it out, or reproject the outputs")
    if plan.transform.is_identity:
        raise ArgumentError(f"{option} needs a georeferenced plan (a world file, or a pixel "
                            "size); in pixel units the coordinates are not in any CRS")
    return dataclasses.replace(plan, crs=given.to_wkt(),
                               source=f"{plan.source}, CRS {crs} from {option}")


def floorplan_from_array(
    array,
    *,
    transform=None,
    crs=None,
    pixel_size=None,
    free_threshold=None,
    invert=False,
    source="array",
):
    """Make a :class:`Floorplan` from an in-memory array.

    Parameters
    ----------
    array : array_like, shape (rows, cols) or (rows, cols, channels)
        Boolean mask (``True`` = free), grey values, or colour with 2 (grey,
        alpha), 3 (RGB) or 4 (RGBA) channels last, as PIL and matplotlib
        give them.  Colour is converted with ITU-R 601 luma; alpha 0 is
        blocked.
    transform : affine.Affine, optional
        Pixel corner to map transform.  Default: identity (pixel units).
    crs : str or None, optional
        WKT, ``"EPSG:nnnn"`` or anything :class:`rasterio.crs.CRS` accepts;
        stored as WKT.
    pixel_size : float, optional
        Map units per pixel for an ungeoreferenced array; gives
        ``Affine(s, 0, 0, 0, -s, rows * s)`` (origin lower left, y up).
        Cannot be combined with ``transform``.
    free_threshold : float, optional
        Pixels with grey ``>= free_threshold`` are free.  Defaults: booleans
        as they are; integer arrays holding only 0 and 1: nonzero is free;
        uint8: 250; uint16: 64250.  Other dtypes need it.
    invert : bool, default False
        Swap free and blocked after thresholding (transparent pixels stay
        blocked).
    source : str, default "array"
        Description kept in :attr:`Floorplan.source`.

    Returns
    -------
    Floorplan

    Raises
    ------
    FloorplanError
        Wrong shape or dtype, or no free pixel.
    ArgumentError
        Invalid transform, crs, pixel_size, threshold, or transform and
        pixel_size both given.

    Notes
    -----
    Unlike :func:`read_floorplan`, an array where every pixel is free is
    accepted: the image edge counts as a wall, so it is one room.

    Examples
    --------
    >>> import numpy as np
    >>> fp = floorplan_from_array(np.array([[0, 255, 255], [0, 0, 255]], np.uint8), pixel_size=0.5)
    >>> fp.free
    array([[False,  True,  True],
           [False, False,  True]])
    >>> tuple(fp.transform)[:6]  # lower-left corner at (0, 0), y up
    (0.5, 0.0, 0.0, 0.0, -0.5, 1.0)
    """
    if not isinstance(source, str):
        raise ArgumentError(f"source must be a str, got {type(source).__name__}")
    try:
        arr = np.asarray(array)
    except Exception as exc:  # noqa: BLE001 - any conversion failure is a bad argument
        raise FloorplanError(f"array cannot be converted to a numpy array ({exc})") from None
    pixel_size = _check_pixel_size(pixel_size)
    free_threshold = _check_threshold(free_threshold)
    invert = _check_invert(invert)
    if arr.ndim == 3 and arr.shape[2] in (1, 2, 3, 4):
        channels = [arr[:, :, k] for k in range(arr.shape[2])]
    elif arr.ndim == 2:
        channels = [arr]
    else:
        raise FloorplanError(
            f"array must have shape (rows, cols) or (rows, cols, 1-4 channels), got {arr.shape}"
        )
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise FloorplanError(f"array is empty (shape {arr.shape})")
    if not (arr.dtype == np.bool_ or np.issubdtype(arr.dtype, np.number)) or np.issubdtype(
        arr.dtype, np.complexfloating
    ):
        raise FloorplanError(f"array has dtype {arr.dtype}; pass a bool, integer or float array")
    rows = arr.shape[0]
    if transform is not None and pixel_size is not None:
        raise ArgumentError("pass either transform= or pixel_size=, not both")
    if pixel_size is not None:
        transform = _local_transform(rows, pixel_size)
    elif transform is None:
        transform = Affine.identity()
    transform = _check_transform(transform)
    crs = _normalise_crs(crs)

    grey, valid, colour = _grey_from_channels(channels, palette=None)
    name = f"array ({source})" if source != "array" else "array"
    free, desc = _threshold(grey, free_threshold, name=name, error=FloorplanError)
    free = _finish(free, valid, invert, name=name, threshold_desc=desc, allow_all_free=True)
    return Floorplan(free, transform, crs, source)


def _grey_from_channels(channels, palette):
    """Grey values and validity (alpha != 0) from 1-4 channels or a palette.

    Returns (grey, valid or None, description of the colour handling).
    """
    if palette is not None:
        (index,) = channels
        lut_size = 65536 if index.dtype == np.uint16 else 256
        lut = np.zeros((lut_size, 4), dtype=np.uint8)
        lut[:, 3] = 255
        for k, entry in palette.items():
            if 0 <= k < lut_size:
                lut[k, : len(entry)] = entry
        grey_lut = _luma(lut[:, 0], lut[:, 1], lut[:, 2])
        idx = index.astype(np.intp, copy=False)
        grey = grey_lut[idx]
        valid = lut[idx, 3] != 0 if (lut[:, 3] == 0).any() else None
        return grey, valid, "palette expanded to ITU-R 601 luma"
    n = len(channels)
    if n == 1:
        return channels[0], None, "grey"
    if n == 2:
        return channels[0], channels[1] != 0, "grey + alpha"
    grey = _luma(channels[0], channels[1], channels[2])
    if n == 3:
        return grey, None, "RGB to ITU-R 601 luma"
    return grey, channels[3] != 0, "RGBA to ITU-R 601 luma"


# ---------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------


def read_floorplan(path, *, band=None, free_threshold=None, invert=False, pixel_size=None, unknown="auto"):
    """Read a floorplan file into a :class:`Floorplan`.

    Parameters
    ----------
    path : str or os.PathLike
        A raster GDAL reads (GeoTIFF, PNG, JPEG, BMP, GIF, PGM, ...; world
        files are honoured), a ROS ``map_server`` ``.yaml``/``.yml``, or a
        Moving AI ``.map``.
    band : int, optional
        1-based band to threshold as grey, skipping colour conversion.
        Without it: 1 band is grey (or a palette), 2 bands grey + alpha,
        3 RGB, 4 RGBA; other counts need ``band=``.
    free_threshold : float, optional
        Pixels with grey ``>= free_threshold`` are free.  Defaults: 250 for
        8-bit data, 64250 for 16-bit, nonzero for 0/1 (1-bit) data; there is
        no default for floating-point or other integer rasters.
    invert : bool, default False
        Swap free and blocked after thresholding (nodata and transparent
        pixels stay blocked).
    pixel_size : float, optional
        Map units per pixel (e.g. metres) for an image without
        georeferencing; gives ``Affine(s, 0, 0, 0, -s, rows * s)`` (origin
        at the lower-left corner, y up) and ``crs=None``.  An error for a
        georeferenced raster, a ROS YAML (it has ``resolution``).
    unknown : "auto", int, sequence of int or None, default "auto"
        Grey value(s) of unobserved space in an occupancy grid (a robot's
        scan), kept as :attr:`Floorplan.unknown`.  ``"auto"``: the grey of
        ROS maps, 205 (``map_saver``) or 127 and 128 (other tools), when it
        is blocked and covers at least 1 % of an 8-bit image.  ``None``: no
        unknown mask.  A ROS YAML always uses its thresholds (unknown where
        ``free_thresh <= p <= occupied_thresh``); only ``None`` turns that off.

    Returns
    -------
    Floorplan
        ``free`` is a C-contiguous bool array; ``crs`` is WKT or None.

    Raises
    ------
    InputFileError
        The file (or the image a ROS YAML names) does not exist.
    FormatError
        Unreadable or unsupported file, malformed YAML / ``.map``,
        floating-point raster without ``free_threshold``.
    BandError
        Ambiguous band count or ``band`` out of range.
    FloorplanError
        No free pixel, or every pixel free.
    MemoryLimitError
        The image would need more memory than is available (checked before
        the pixels are read, at :data:`READ_BYTES_PER_PIXEL` bytes a pixel).
    ArgumentError
        Invalid option, or an option that conflicts with the file.

    Notes
    -----
    Images: grey is ITU-R 601 luma ``0.299 R + 0.587 G + 0.114 B`` rounded
    to the nearest integer; palette images are expanded through their colour
    table; alpha 0 and nodata are blocked.  Without georeferencing the
    transform is the identity (x = col, y = row, pixel units, y down) unless
    ``pixel_size`` is given.

    ROS YAML (``image, resolution, origin: [x, y, yaw], negate,
    occupied_thresh, free_thresh``, optional ``mode``): the image path is
    relative to the YAML; colour channels are averaged (alpha ignored, as
    ROS does); ``p = (255 - v) / 255`` (``negate: 0``) or ``v / 255``
    (``negate: 1``); free where ``p < free_thresh``, so unknown and occupied
    are blocked; unknown where ``p <= occupied_thresh`` too (trinary and
    scale modes).  ``mode: raw`` takes value 0 as free and 255 as unknown.  The transform puts
    the lower-left pixel corner at ``origin`` (y up), rotated by ``yaw``
    about it; ``crs`` is None.

    Moving AI ``.map``: ``.``, ``G`` and ``S`` are free, everything else
    blocked; transform identity (x = col, y = row) unless ``pixel_size``.

    Examples
    --------
    >>> fp = read_floorplan("plan.tif")  # doctest: +SKIP
    >>> fp = read_floorplan("scan.png", pixel_size=0.05)  # doctest: +SKIP
    """
    return _read_floorplan(path, band=band, free_threshold=free_threshold, invert=invert,
                           pixel_size=pixel_size, unknown=unknown, geographic_ok=False)


def _read_floorplan(path, *, band, free_threshold, invert, pixel_size, unknown="auto", geographic_ok):
    """:func:`read_floorplan`; ``geographic_ok=True`` keeps a plan in a geographic CRS.

    (A building reprojects such a floor onto its first floor's grid.)
    """
    p = _input_path(path)
    free_threshold = _check_threshold(free_threshold)
    invert = _check_invert(invert)
    pixel_size = _check_pixel_size(pixel_size)
    unknown = _check_unknown(unknown)
    if band is not None and (isinstance(band, bool) or not isinstance(band, (int, np.integer))):
        raise ArgumentError(f"band must be a 1-based band number (int), got {band!r}")
    suffix = p.suffix.lower()
    if suffix in (".yaml", ".yml"):
        for value, option in ((band, "band"), (free_threshold, "free_threshold"), (pixel_size, "pixel_size")):
            if value is not None:
                raise ArgumentError(
                    f"{option}= does not apply to the ROS map YAML {p}: its resolution, "
                    "negate and free_thresh decide; remove the option"
                )
        plan = _read_ros_yaml(p, invert)
        return plan if unknown is not None else replace(plan, unknown=None)
    if suffix == ".map" and _looks_like_movingai(p):
        for value, option in ((band, "band"), (free_threshold, "free_threshold")):
            if value is not None:
                raise ArgumentError(
                    f"{option}= does not apply to the Moving AI map {p}; remove the option"
                )
        return _read_movingai(p, invert, pixel_size)
    plan = _read_raster(p, band, free_threshold, invert, pixel_size, unknown)
    problem = None if geographic_ok else _geographic_problem(plan, f"floorplan {p}")
    if problem:
        raise FloorplanError(problem)
    return plan


def _geographic_problem(plan, name):
    """Why ``plan`` cannot be used as it is when its CRS is geographic, else None.

    A plan in longitude/latitude (EPSG:4326, ...) has pixels in degrees, so
    areas, door widths and distances would come out in (square) degrees.
    """
    if plan.crs is None:
        return None
    import pyproj

    crs = pyproj.CRS.from_wkt(plan.crs)
    if not crs.is_geographic:
        return None
    epsg = crs.to_epsg()
    label = f"{crs.name} (EPSG:{epsg})" if epsg else crs.name
    return (f"{name} is in the geographic CRS {label}: its pixels are in degrees, so areas, door "
            "widths and distances would be in degrees; reproject it to a projected CRS in metres "
            "first (the UTM zone or national grid of the building), e.g. 'gdalwarp -t_srs EPSG:25832 "
            "-r near plan.tif plan_utm.tif' or QGIS Raster > Projections > Warp (Reproject) with "
            "nearest-neighbour resampling")


#: Grey values of unknown space that ``unknown="auto"`` looks for (ROS map_saver; other tools).
UNKNOWN_GREYS = ((205,), (127, 128))
#: ... when they cover at least this share of the image.
UNKNOWN_SHARE = 0.01


def _check_unknown(unknown):
    """``unknown`` as "auto", None or a tuple of grey values (ArgumentError otherwise)."""
    if unknown is None or (isinstance(unknown, str) and unknown == "auto"):
        return unknown
    values = unknown if isinstance(unknown, (list, tuple)) else (unknown,)
    if not values or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 0 <= v <= 65535
                             for v in values):
        raise ArgumentError(
            f"unknown must be 'auto', None or the grey value(s) of unknown space (integers 0-65535), "
            f"got {unknown!r}"
        )
    return tuple(int(v) for v in values)


def _unknown_mask(grey, free, unknown):
    """(mask or None, description) of the unknown pixels of a grey image (see :func:`read_floorplan`)."""
    if unknown is None or grey.dtype == np.bool_ or not np.issubdtype(grey.dtype, np.integer):
        return None, None
    if unknown == "auto":
        if grey.dtype != np.uint8 or not grey.size:
            return None, None
        counts = np.bincount(grey.ravel(), minlength=256)
        for values in UNKNOWN_GREYS:
            if counts[list(values)].sum() >= UNKNOWN_SHARE * grey.size:
                mask = np.isin(grey, values) & ~free
                if mask.any():
                    return mask, f"unknown grey {'/'.join(map(str, values))} (auto)"
        return None, None
    mask = np.isin(grey, unknown)
    mask &= ~free
    return mask, f"unknown grey {'/'.join(map(str, unknown))}"


def _input_path(path):
    if not isinstance(path, (str, os.PathLike)):
        raise ArgumentError(f"path must be a file path (str or os.PathLike), got {path!r}")
    p = existing_path(path, "floorplan file")
    if p.is_dir():
        raise InputFileError(f"floorplan path {p} is a folder; give a raster, .yaml or .map file")
    return p


def _looks_like_movingai(p):
    with open(p, "rb") as fh:
        words = fh.read(64).split()
    return bool(words) and words[0].lower() == b"type"


class _OpenRaster:
    """Open a raster with rasterio, silencing NotGeoreferencedWarning.

    ``georeferenced_by_gdal`` is False when GDAL reported no geotransform
    (rasterio then gives an identity or, for some drivers, a garbage
    transform, which must not be used).
    """

    def __init__(self, path):
        self.path = path

    def __enter__(self):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                self.ds = rasterio.open(self.path)
            except _RASTERIO_ERRORS as exc:
                raise FormatError(
                    f"cannot read {self.path} as a raster ({exc}); supported: {_SUPPORTED_INPUTS}"
                ) from None
        self.georeferenced_by_gdal = True
        for w in caught:
            if issubclass(w.category, NotGeoreferencedWarning):
                self.georeferenced_by_gdal = False
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        return self

    def __exit__(self, *exc):
        self.ds.close()
        return False


def _world_file(p):
    """The world file beside image ``p``, or None.

    Looks for the usual names: first and last letter of the extension + w
    (``.pgw`` for ``.png``, ``.pmw`` for ``.pgm``), extension + w
    (``.pngw``), first two letters + w (``.pgw`` for ``.pgm``), ``.wld``.
    """
    ext = p.suffix[1:]
    candidates = []
    if ext:
        candidates = [ext[0] + ext[-1] + "w", ext + "w", ext[:2] + "w"]
    candidates.append("wld")
    for cand in candidates:
        for variant in (cand.lower(), cand.upper()):
            wf = p.with_suffix("." + variant)
            if wf.is_file():
                return wf
    return None


def _read_world_file(wf):
    """Parse a 6-line world file into a pixel-corner transform.

    World files give A, D, B, E, C, F where (C, F) is the CENTRE of the
    upper-left pixel; the corner is half a pixel further.
    """
    try:
        lines = [ln.strip() for ln in wf.read_text(encoding="ascii", errors="replace").splitlines()]
        values = [float(ln) for ln in lines if ln]
    except ValueError:
        values = []
    if len(values) != 6 or not all(math.isfinite(v) for v in values):
        raise FormatError(f"world file {wf} must hold 6 numbers, one a line (A, D, B, E, C, F)")
    a, d, b, e, c, f = values
    transform = Affine(a, b, c - 0.5 * a - 0.5 * b, d, e, f - 0.5 * d - 0.5 * e)
    return _check_geotransform(transform, f"world file {wf} (A, D, B, E = {a:g}, {d:g}, {b:g}, {e:g})",
                               "the world file's first four lines")


def _check_geotransform(transform, what, fix):
    """``transform`` read from a file, or FormatError when it is degenerate or not finite.

    ``what`` names the file and its transform in the message, ``fix`` how
    to repair it (the georeferencing, not ``pixel_size``, is wrong).
    """
    if not all(math.isfinite(v) for v in transform[:6]):
        raise FormatError(f"{what} holds a non-finite number ({', '.join(f'{v:g}' for v in transform[:6])}); "
                          f"fix the georeferencing ({fix}, or the QGIS Georeferencer)")
    if transform.determinant == 0:
        raise FormatError(f"{what} has a zero pixel size or collapses the image onto a line "
                          f"(scale terms {transform.a:g}, {transform.b:g}, {transform.d:g}, {transform.e:g}); "
                          f"fix the georeferencing ({fix}, or the QGIS Georeferencer)")
    return transform


def _informative(interps):
    """True if the colour interpretation says more than gray/undefined."""
    return any(ci not in (ColorInterp.undefined, ColorInterp.gray) for ci in interps)


def _raster_layout(ds, p, band):
    """Decide how to read the bands: returns (indexes, mode)."""
    count = ds.count
    interps = tuple(ds.colorinterp)
    if band is not None:
        if not 1 <= band <= count:
            raise BandError(f"band={band} is out of range: raster {p} has {count} band(s) (1..{count})")
        return [int(band)], "band"
    expected = {
        2: (ColorInterp.gray, ColorInterp.alpha),
        3: (ColorInterp.red, ColorInterp.green, ColorInterp.blue),
        4: (ColorInterp.red, ColorInterp.green, ColorInterp.blue, ColorInterp.alpha),
    }
    if count == 1:
        return [1], "palette" if interps[0] == ColorInterp.palette else "grey"
    if count in expected:
        if _informative(interps) and interps != expected[count]:
            names = ", ".join(ci.name for ci in interps)
            raise BandError(
                f"raster {p} has {count} bands with colour interpretation ({names}), not "
                f"{'/'.join(ci.name for ci in expected[count])}; pass band=K (1..{count})"
            )
        return list(range(1, count + 1)), {2: "grey+alpha", 3: "rgb", 4: "rgba"}[count]
    raise BandError(f"raster {p} has {count} bands; pass band=K (1..{count})")


def _colormap(ds):
    """Band 1's colour table as {index: (r, g, b, a)}, or None."""
    try:
        return ds.colormap(1)
    except ValueError:
        return None


def _read_raster(p, band, free_threshold, invert, pixel_size, unknown=None):
    with _OpenRaster(p) as opened:
        ds = opened.ds
        if ds.count == 0:
            raise FormatError(f"raster {p} has no bands; supported: {_SUPPORTED_INPUTS}")
        indexes, mode = _raster_layout(ds, p, band)
        dtypes = {ds.dtypes[i - 1] for i in indexes}
        if any(np.issubdtype(np.dtype(dt), np.complexfloating) for dt in dtypes):
            raise FormatError(f"raster {p} has complex values, which cannot be a floorplan")
        # Georeferencing (from metadata only; no pixels read yet).
        world = None
        crs = ds.crs.to_wkt() if ds.crs else None
        if opened.georeferenced_by_gdal:
            transform = ds.transform
            gcps, _ = ds.gcps
            if transform.is_identity and gcps:
                raise FormatError(
                    f"raster {p} is georeferenced by ground control points only; warp it to a "
                    "north-up grid first (e.g. gdalwarp or QGIS Georeferencer)"
                )
            _check_geotransform(transform, f"the geotransform of raster {p}", "gdal_edit.py -a_ullr or -a_gt")
        else:
            transform = Affine.identity()
            world = _world_file(p)
            if world is not None:
                transform = _read_world_file(world)
        georeferenced = crs is not None or not transform.is_identity
        if pixel_size is not None:
            if georeferenced:
                raise ArgumentError(
                    f"pixel_size={pixel_size:g} conflicts with the georeferencing of {p} "
                    f"(pixel size {math.hypot(transform.a, transform.d):g}); remove pixel_size="
                )
            transform = _local_transform(ds.height, pixel_size)
        memory_check((ds.height, ds.width), READ_BYTES_PER_PIXEL, what=f"reading {p}")

        try:
            data = ds.read(indexes)
            palette = _colormap(ds) if mode == "palette" else None
            valid = None
            if mode == "band":
                if ds.mask_flag_enums[indexes[0] - 1] != [MaskFlags.all_valid]:
                    valid = ds.read_masks(indexes[0]) != 0
            elif any(flags != [MaskFlags.all_valid] for flags in ds.mask_flag_enums):
                valid = ds.dataset_mask() != 0
        except _RASTERIO_ERRORS as exc:
            raise _pixels_error(p, exc) from None
        driver = ds.driver

    channels = list(data)
    if mode == "band":
        grey, alpha_valid, colour = channels[0], None, f"band {indexes[0]}"
    elif mode == "palette" and palette is None:
        grey, alpha_valid, colour = channels[0], None, "palette without colour table, indexes as grey"
    else:
        grey, alpha_valid, colour = _grey_from_channels(channels, palette)
    del data, channels
    if alpha_valid is not None:
        valid = alpha_valid if valid is None else (valid & alpha_valid)
    free, desc = _threshold(grey, free_threshold, name=f"raster {p}", error=FormatError)
    free = _finish(
        free, valid, invert, name=f"raster {p}", threshold_desc=desc, allow_all_free=False
    )
    unknown, unknown_desc = _unknown_mask(grey, free, unknown)
    del grey
    parts = [f"{p} ({driver}", colour, desc] + ([unknown_desc] if unknown_desc else [])
    if invert:
        parts.append("inverted")
    if valid is not None:
        parts.append("nodata/transparent blocked")
    if world is not None:
        parts.append(f"world file {world.name}")
    if pixel_size is not None:
        parts.append(f"pixel_size {pixel_size:g}")
    return Floorplan(free, transform, crs, ", ".join(parts) + ")", unknown)


def _read_ros_yaml(p, invert):
    meta = read_yaml(p, what="ROS map YAML")
    if not isinstance(meta, dict):
        raise FormatError(
            f"ROS map YAML {p} must be a mapping with keys image, resolution, origin, "
            "negate, occupied_thresh, free_thresh"
        )
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise FormatError(f"ROS map YAML {p} lacks the key '{key}'")

    def number(key, default=None, lo=None, hi=None):
        value = finite_number(meta.get(key, default), key, f"ROS map YAML {p}")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise FormatError(f"ROS map YAML {p}: '{key}' = {value} must be in [{lo}, {hi}]")
        return float(value)

    resolution = number("resolution")
    if resolution <= 0:
        raise FormatError(f"ROS map YAML {p}: 'resolution' must be positive, got {resolution}")
    free_thresh = number("free_thresh", 0.196, 0.0, 1.0)
    occupied_thresh = number("occupied_thresh", 0.65, 0.0, 1.0)
    negate = meta.get("negate", 0)
    if negate not in (0, 1) or isinstance(negate, float):
        raise FormatError(f"ROS map YAML {p}: 'negate' must be 0 or 1, got {short_repr(negate)}")
    origin = meta["origin"]
    if not isinstance(origin, (list, tuple)) or len(origin) not in (2, 3):
        raise FormatError(f"ROS map YAML {p}: 'origin' must be [x, y, yaw], got {short_repr(origin)}")
    ox, oy, yaw = (finite_number(v, f"origin {k}", f"ROS map YAML {p}")
                   for v, k in zip([*origin, 0.0][:3], ("x", "y", "yaw")))
    mode = meta.get("mode", "trinary")
    if not isinstance(mode, str) or mode not in ("trinary", "scale", "raw"):
        raise FormatError(
            f"ROS map YAML {p}: 'mode' must be trinary, scale or raw, got {short_repr(mode)}"
        )
    image = meta["image"]
    if not isinstance(image, str) or not image:
        raise FormatError(f"ROS map YAML {p}: 'image' must be a file name, got {short_repr(image)}")
    img = Path(image).expanduser()
    if not img.is_absolute():
        img = p.parent / img
    if not img.is_file():
        raise InputFileError(f"ROS map YAML {p} names the image {img}, which does not exist")

    with _OpenRaster(img) as opened:
        ds = opened.ds
        rows, cols = ds.height, ds.width
        memory_check((rows, cols), READ_BYTES_PER_PIXEL, what=f"reading {img}")
        try:
            data = ds.read()
            palette = _colormap(ds) if ds.count == 1 and ds.colorinterp[0] == ColorInterp.palette else None
        except _RASTERIO_ERRORS as exc:
            raise _pixels_error(img, exc) from None
        dtype = np.dtype(ds.dtypes[0])
    if palette is not None:
        lut = np.zeros((256, 3), dtype=np.float64)
        for k, entry in palette.items():
            if 0 <= k < 256:
                lut[k] = entry[:3]
        avg = lut[data[0].astype(np.intp)].mean(axis=2)
        full = 255.0
    else:
        if dtype not in (np.uint8, np.uint16):
            raise FormatError(
                f"image {img} of the ROS map YAML {p} has {dtype} values; ROS maps are 8-bit images"
            )
        n_colour = data.shape[0] - 1 if data.shape[0] in (2, 4) else data.shape[0]
        avg = data[:n_colour].mean(axis=0, dtype=np.float64)
        full = float(np.iinfo(dtype).max)
    del data
    if negate:
        avg = full - avg
    if mode == "raw":
        free = avg == 0
        unknown = avg == full
        desc = "mode raw, value 0 = free"
    else:
        occupancy = (full - avg) / full
        free = occupancy < free_thresh
        unknown = occupancy <= occupied_thresh  # and not free: ROS map_server's "unknown" (-1)
        desc = f"mode {mode}, free where occupancy < free_thresh={free_thresh:g}"
    free = _finish(
        free, None, invert, name=f"ROS map {p}", threshold_desc=desc, allow_all_free=False
    )
    unknown &= ~free
    if unknown.any():
        desc += f", unknown where occupancy <= occupied_thresh={occupied_thresh:g}"
    else:
        unknown = None
    # Lower-left pixel corner at the origin, y up, then rotated by yaw about it.
    cos, sin = math.cos(yaw), math.sin(yaw)
    top = rows * resolution
    transform = Affine(
        cos * resolution, sin * resolution, ox - sin * top,
        sin * resolution, -cos * resolution, oy + cos * top,
    )
    source = (
        f"{p} (ROS map_server YAML, image {img.name}, negate {int(negate)}, {desc}"
        + (", inverted" if invert else "")
        + f", resolution {resolution:g}, origin ({ox:g}, {oy:g}, {yaw:g}))"
    )
    return Floorplan(free, transform, None, source, unknown)


def _read_movingai(p, invert, pixel_size):
    header = {}
    with open(p, "rb") as fh:
        lineno = 0

        def next_line():
            nonlocal lineno
            line = fh.readline()
            lineno += 1
            return line

        first = next_line().split()
        if len(first) != 2 or first[0].lower() != b"type":
            raise FormatError(f"Moving AI map {p}, line 1: expected 'type octile'")
        while True:
            raw = next_line()
            if not raw:
                raise FormatError(f"Moving AI map {p}, line {lineno}: file ends before the 'map' line")
            words = raw.split()
            if words == [b"map"]:
                break
            if len(words) == 2 and words[0] in (b"height", b"width") and words[1].isdigit():
                header[words[0].decode()] = int(words[1])
                continue
            raise FormatError(
                f"Moving AI map {p}, line {lineno}: expected 'height H', 'width W' or 'map', "
                f"got {raw.decode('latin-1').strip()!r}"
            )
        if "height" not in header or "width" not in header:
            missing = " and ".join(k for k in ("height", "width") if k not in header)
            raise FormatError(f"Moving AI map {p}, line {lineno}: the header lacks {missing}")
        rows, cols = header["height"], header["width"]
        if rows <= 0 or cols <= 0:
            raise FormatError(f"Moving AI map {p}: height and width must be positive, got {rows} x {cols}")
        memory_check((rows, cols), READ_BYTES_PER_PIXEL, what=f"reading {p}")
        grid = np.empty((rows, cols), dtype=np.uint8)
        for r in range(rows):
            raw = next_line()
            if not raw:
                raise FormatError(
                    f"Moving AI map {p}, line {lineno}: file ends after {r} of {rows} map rows"
                )
            line = raw.rstrip(b"\r\n")
            if len(line) != cols:
                raise FormatError(
                    f"Moving AI map {p}, line {lineno}: row {r} has {len(line)} cells, "
                    f"the header says width {cols}"
                )
            grid[r] = np.frombuffer(line, dtype=np.uint8)
        for raw in iter(next_line, b""):
            if raw.strip():
                raise FormatError(
                    f"Moving AI map {p}, line {lineno}: more rows than the header's height {rows}"
                )
    free = np.isin(grid, np.frombuffer(_MOVINGAI_FREE, dtype=np.uint8))
    del grid
    desc = "'.', 'G', 'S' free"
    free = _finish(free, None, invert, name=f"Moving AI map {p}", threshold_desc=desc, allow_all_free=False)
    if pixel_size is not None:
        transform = _local_transform(rows, pixel_size)
    else:
        transform = Affine.identity()
    source = (
        f"{p} (Moving AI map, {desc}"
        + (", inverted" if invert else "")
        + (f", pixel_size {pixel_size:g}" if pixel_size is not None else "")
        + ")"
    )
    return Floorplan(free, transform, None, source)


# ---------------------------------------------------------------------------
# Vector layers, tables, JSON and checksums
# ---------------------------------------------------------------------------


def existing_path(path, what, *, hint=""):
    """``path`` as an existing :class:`pathlib.Path` (a file or a folder).

    Parameters
    ----------
    path : str or os.PathLike
    what : str
        What the path is, for the messages (e.g. ``"events file"``).
    hint : str, optional
        Appended to the message of a missing path (e.g. how to make it).

    Raises
    ------
    ArgumentError
        ``path`` is not a path.
    InputFileError
        Nothing exists at ``path``: ``"{what} {path} does not exist{hint}"``.

    Examples
    --------
    >>> existing_path("no-such-file.gpkg", "room layer")
    Traceback (most recent call last):
    ...
    indoortopo.errors.InputFileError: room layer no-such-file.gpkg does not exist
    """
    try:
        p = Path(os.fspath(path)).expanduser()
    except TypeError:
        raise ArgumentError(f"{what} must be a path (str or os.PathLike), got {path!r}") from None
    if not p.exists():
        raise InputFileError(f"{what} {p} does not exist{hint}")
    return p


def list_layers(path, *, what="vector file"):
    """Layer names of a vector file (pyogrio when present, else fiona).

    A missing file raises :class:`InputFileError`, one GDAL cannot read
    :class:`FormatError` (``"cannot read {what} {path}: ..."``).
    """
    p = existing_path(path, what)
    try:
        try:
            import pyogrio
        except ImportError:
            import fiona
            return list(fiona.listlayers(str(p)))
        return [str(r[0]) for r in pyogrio.list_layers(str(p))]
    except Exception as exc:  # GDAL drivers raise many kinds
        raise FormatError(f"cannot read {what} {p}: {exc}") from None


def choose_layer(path, names, layer=None, *, preferred, what, option):
    """The layer to read from a file with the layers ``names``.

    ``layer`` when given (it must exist), else ``preferred`` when the file
    has it, else the only layer.

    Parameters
    ----------
    path : str or os.PathLike
        The file, for the messages.
    names : sequence of str
        Its layers (:func:`list_layers`).
    layer : str, optional
    preferred : str
    what, option : str
        What the layer is and how to choose it, for the messages (e.g.
        ``"room layer"``, ``"layer=... / --rooms-layer"``).

    Raises
    ------
    ArgumentError
        ``layer`` is not in the file, or the file has several layers and
        none is ``preferred``.

    Examples
    --------
    >>> choose_layer("x.gpkg", ["doors", "rooms"], preferred="rooms", what="room layer", option="layer=")
    'rooms'
    """
    if layer is not None:
        if layer not in names:
            raise ArgumentError(f"{path} has no layer {layer!r}; its layers are {', '.join(names)}")
        return layer
    if preferred in names:
        return preferred
    if len(names) == 1:
        return names[0]
    raise ArgumentError(f"{path} has the layers {', '.join(names)}; choose the {what} ({option})")


def read_vector(path, *, layer=None, what="vector layer"):
    """Read one layer of a vector file (any format GDAL reads).

    Parameters
    ----------
    path : str or os.PathLike
        GeoPackage, Shapefile, GeoJSON, CSV, ...
    layer : str, optional
        Layer of a multi-layer file (default: the first).
    what : str
        What the layer is, for the messages (e.g. ``"events"``).

    Returns
    -------
    geopandas.GeoDataFrame
        A table without geometry comes as a plain pandas DataFrame (with
        pyogrio; fiona gives a GeoDataFrame without geometries).  Which
        geometry types and fields are acceptable is for the caller to check.

    Raises
    ------
    InputFileError
        No such file.
    FormatError
        GDAL cannot read it, or it has no layer ``layer``:
        ``"cannot read {what} {path} (layer ...): ..."``.
    """
    p = existing_path(path, what)
    import geopandas as gpd  # heavy: only when a layer is read

    try:
        if layer is None:
            return gpd.read_file(p)
        return gpd.read_file(p, layer=layer)
    except Exception as exc:  # GDAL drivers raise many kinds
        raise FormatError(f"cannot read {what} {p}"
                          + (f" (layer {layer!r})" if layer else "") + f": {exc}") from None


def read_table(path, *, what="table"):
    """Read a CSV or text table (any delimiter pandas sniffs) as a pandas DataFrame.

    Raises
    ------
    InputFileError
        No such file.
    FormatError
        Not a table: ``"cannot read {what} {path} as CSV: ..."``.
    """
    p = existing_path(path, what)
    import pandas as pd

    try:
        return pd.read_csv(p, sep=None, engine="python")
    except Exception as exc:  # pandas raises many kinds (ParserError, UnicodeDecodeError, ...)
        raise FormatError(f"cannot read {what} {p} as CSV: {exc}") from None


def read_json(path, *, what="JSON file"):
    """Read a UTF-8 JSON file (as :func:`write_json` writes it).

    A missing file raises :class:`InputFileError`; an unreadable one, or
    one that is not JSON, :class:`FormatError` (``"cannot read {what}
    {path} as JSON: ..."``).
    """
    p = existing_path(path, what)
    try:
        with open(p, encoding="utf-8") as fh:
            return json.load(fh)
    except (OSError, ValueError) as exc:  # ValueError: JSONDecodeError, UnicodeDecodeError
        raise FormatError(f"cannot read {what} {p} as JSON: {exc}") from None


#: Largest YAML file :func:`read_yaml` parses, in bytes.  ROS map YAMLs and
#: building files are a few hundred bytes, a manifest of 10 000 plans about
#: 1 MiB; larger files are refused before they are parsed.
YAML_MAX_BYTES = 8 * 2**20

#: Most nodes a YAML document may hold once its aliases (``*name``) are
#: expanded (each scalar, list and mapping is a node).  Shared anchors such
#: as ``<<: *defaults`` count once per use; a "billion laughs" document,
#: whose few lines expand to 10**9 nodes, is refused.
YAML_MAX_NODES = 2_000_000


def _yaml_children(node):
    import yaml

    if isinstance(node, yaml.MappingNode):
        return [x for pair in node.value for x in pair]
    if isinstance(node, yaml.SequenceNode):
        return node.value
    return ()


def _yaml_expanded_nodes(root, limit, name):
    """Nodes of the YAML graph ``root`` with every alias expanded (FormatError above ``limit``)."""
    memo, open_ = {}, set()
    stack = [(root, False)]
    while stack:
        node, finished = stack.pop()
        key = id(node)
        if finished:
            open_.discard(key)
            n = 1 + sum(memo[id(c)] for c in _yaml_children(node))
            if n > limit:
                raise FormatError(
                    f"{name} expands to more than {limit} values through its aliases (*name) "
                    "(a 'billion laughs' document?); refused: write the values out or use fewer aliases")
            memo[key] = n
            continue
        if key in memo:
            continue
        if key in open_:
            raise FormatError(f"{name} has an alias (*name) inside its own anchor (&name), a value "
                              "that contains itself; refused")
        open_.add(key)
        stack.append((node, True))
        stack.extend((c, False) for c in _yaml_children(node) if id(c) not in memo)
    return memo[id(root)]


def read_yaml(path, *, what="YAML file"):
    """Read a YAML file safely and within bounds: the one YAML reader of indoortopo.

    Parameters
    ----------
    path : str or os.PathLike
    what : str
        What the file is, for the messages (e.g. ``"ROS map YAML"``).

    Returns
    -------
    object
        The document as plain Python values (``yaml.safe_load`` types: no
        ``!!python`` tags).  An empty file gives None.

    Raises
    ------
    InputFileError
        No such file.
    FormatError
        Not UTF-8, not YAML, several documents, larger than
        :data:`YAML_MAX_BYTES`, or more than :data:`YAML_MAX_NODES` values
        once its aliases are expanded, or an alias inside its own anchor.

    Notes
    -----
    The limits bound the time and memory of a hostile file: the size is
    checked before reading, the expanded node count on the composed node
    graph (shared nodes counted by memoisation, so the check is linear in
    the file, not in the expansion) before any Python value is built.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "map.yaml"
    >>> _ = f.write_text("image: map.pgm\\nresolution: 0.05\\norigin: [0, 0, 0]\\n")
    >>> read_yaml(f)["origin"]
    [0, 0, 0]
    """
    import yaml

    p = existing_path(path, what)
    name = f"{what} {p}"
    try:
        size = p.stat().st_size
        if size > YAML_MAX_BYTES:
            raise FormatError(
                f"{name} has {_format_bytes(size)}, more than the {_format_bytes(YAML_MAX_BYTES)} a "
                "YAML file may have here; refused (is it the right file?)")
        with open(p, "rb") as fh:
            text = fh.read(YAML_MAX_BYTES + 1).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FormatError(f"{name} is not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise InputFileError(f"cannot read {name}: {exc.strerror or exc}") from None
    loader_class = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    loader = loader_class(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _yaml_expanded_nodes(node, YAML_MAX_NODES, name)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise FormatError(f"{name} is not valid YAML: {_short(str(exc), 400)}") from None
    except RecursionError:
        raise FormatError(f"{name} nests its values too deeply; refused") from None
    finally:
        loader.dispose()


def _short(text, limit=200):
    """``text`` cut to ``limit`` characters (with "...")."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


_REPR = None


def short_repr(value, limit=80):
    """A repr of ``value`` for a message, bounded in length and in the work it takes.

    Long strings, lists and mappings are elided (:mod:`reprlib`), so a
    hostile value (a huge or self-referencing list from a YAML file) is
    quoted in a bounded time.

    Examples
    --------
    >>> short_repr(list(range(100)))
    '[0, 1, 2, 3, 4, 5, ...]'
    >>> short_repr("x" * 1000, limit=20)
    "'xxxxxxxxxxxxxxxx..."
    """
    global _REPR
    if _REPR is None:
        import reprlib

        r = reprlib.Repr()
        r.maxlevel = 3
        r.maxstring = r.maxother = 60
        r.maxlist = r.maxtuple = r.maxdict = r.maxset = r.maxfrozenset = r.maxdeque = r.maxarray = 6
        _REPR = r
    return _short(_REPR.repr(value), limit)


def finite_number(value, key, where, *, integer=False):
    """``value`` as a finite float (or int), else FormatError naming ``where`` and ``key``.

    For numbers read from files: ``where`` names the file (and row), ``key``
    the field.  Booleans, text, NaN and infinities are refused.

    Examples
    --------
    >>> finite_number(0.05, "resolution", "map.yaml")
    0.05
    >>> finite_number(float("inf"), "origin x", "map.yaml")
    Traceback (most recent call last):
    ...
    indoortopo.errors.FormatError: map.yaml: 'origin x' must be a finite number, got inf
    """
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
    if ok:
        try:
            f = float(value)
        except OverflowError:  # an int beyond the float range
            f = math.inf
        if math.isfinite(f):
            if not integer:
                return f
            if isinstance(value, (int, np.integer)) or f.is_integer():
                return int(value)
    kind = "an integer" if integer else "a finite number"
    raise FormatError(f"{where}: '{key}' must be {kind}, got {short_repr(value)}")


def _sha256(files):
    h = hashlib.sha256()
    for f in files:
        with open(f, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()


def file_checksum(path):
    """SHA-256 (hex) of a file's bytes, read in 1 MiB blocks.

    Raises
    ------
    InputFileError
        No such file.
    """
    return _sha256([existing_path(path, "file")])


def dataset_checksum(path):
    """SHA-256 (hex) of a vector dataset: a file, a shapefile set or a folder.

    A ``.shp`` path hashes its ``.shp``, ``.dbf``, ``.shx`` and ``.prj``
    files, a folder every file in it (sorted by name), anything else the
    file itself (as :func:`file_checksum`).
    """
    p = existing_path(path, "vector dataset")
    if p.is_dir():
        files = sorted(f for f in p.iterdir() if f.is_file())
    elif p.suffix.lower() == ".shp":
        files = sorted(f for f in p.parent.glob(p.stem + ".*")
                       if f.suffix.lower() in (".shp", ".dbf", ".shx", ".prj"))
    else:
        files = [p]
    return _sha256(files)


# ---------------------------------------------------------------------------
# Memory
# ---------------------------------------------------------------------------


def _format_bytes(n):
    for unit, size in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{int(n)} bytes"


def _available_memory():
    """Bytes of memory available to this process, or None if unknown."""
    override = os.environ.get(MEMORY_LIMIT_ENV)
    if override is not None and override.strip():
        try:
            value = int(float(override))
        except ValueError:
            raise ArgumentError(
                f"environment variable {MEMORY_LIMIT_ENV}={override!r} is not a number of bytes; "
                "set it to an integer or unset it"
            ) from None
        if value < 0:
            raise ArgumentError(f"environment variable {MEMORY_LIMIT_ENV}={override!r} is negative")
        return value
    available = None
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    available = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        available = None
    if available is None:
        try:
            available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            available = None
    # A cgroup (container) limit can be tighter than the machine's memory.
    try:
        limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
        if limit != "max":
            used = int(Path("/sys/fs/cgroup/memory.current").read_text().strip())
            room = max(int(limit) - used, 0)
            available = room if available is None else min(available, room)
    except (OSError, ValueError):
        pass
    return available


def memory_check(shape, bytes_per_pixel, *, what):
    """Raise :class:`MemoryLimitError` if a job would not fit in memory.

    Parameters
    ----------
    shape : tuple of int
        Raster shape, e.g. (rows, cols).
    bytes_per_pixel : float
        Estimated working memory per pixel.
    what : str
        What needs the memory, for the message (e.g. ``"reading plan.tif"``).

    Notes
    -----
    Available memory is ``MemAvailable`` from ``/proc/meminfo`` (fallback:
    ``os.sysconf``), capped by a cgroup v2 limit if there is one.  The
    environment variable ``INDOORTOPO_MEMORY_LIMIT`` (bytes) overrides it.
    If the amount cannot be found the check passes.

    Examples
    --------
    >>> memory_check((100, 100), 40, what="a tiny plan")
    """
    try:
        dims = [int(s) for s in shape]
        bpp = float(bytes_per_pixel)
    except (TypeError, ValueError):
        raise ArgumentError(
            f"memory_check needs a shape of ints and a number of bytes, got {shape!r}, {bytes_per_pixel!r}"
        ) from None
    if any(d < 0 for d in dims) or not bpp >= 0:
        raise ArgumentError(f"memory_check: negative shape {shape!r} or bytes_per_pixel {bytes_per_pixel!r}")
    need = math.prod(dims) * bpp
    available = _available_memory()
    if available is None or need <= available:
        return
    raise MemoryLimitError(
        f"{what} needs about {_format_bytes(need)} ({' x '.join(map(str, dims))} pixels), "
        f"this machine has {_format_bytes(available)} available; crop or downsample the "
        "floorplan (or free memory) and try again"
    )


# ---------------------------------------------------------------------------
# Output paths
# ---------------------------------------------------------------------------


def _output_path(path):
    try:
        p = Path(os.fspath(path)).expanduser()
    except TypeError:
        raise ArgumentError(f"output path must be a str or os.PathLike, got {path!r}") from None
    if not str(path).strip():
        raise OutputPathError("output path is empty; give a file name")
    try:
        os.fsencode(p).decode("utf-8")
    except UnicodeError:
        shown = os.fsencode(p).decode("utf-8", "backslashreplace")
        raise OutputPathError(
            f"the output name {shown} is not valid UTF-8 (GDAL, GeoPackage and QGIS need UTF-8 "
            "file names); rename it with letters your system writes as UTF-8") from None
    return p


def vector_driver(path):
    """OGR driver for a vector output path.

    Parameters
    ----------
    path : str or os.PathLike
        ``.gpkg`` file, ``.shp`` file, or a folder (existing, or a new path
        without suffix) for one shapefile per layer.

    Returns
    -------
    str
        ``"GPKG"`` or ``"ESRI Shapefile"``.

    Raises
    ------
    OutputPathError
        Any other suffix.

    Examples
    --------
    >>> vector_driver("rooms.gpkg"), vector_driver("out/rooms.shp"), vector_driver("out/shapes")
    ('GPKG', 'ESRI Shapefile', 'ESRI Shapefile')
    """
    p = _output_path(path)
    suffix = p.suffix.lower()
    if suffix == ".gpkg":
        return "GPKG"
    if suffix == ".shp" or suffix == "" or p.is_dir():
        return "ESRI Shapefile"
    raise OutputPathError(
        f"cannot tell the vector format of {p}: use a .gpkg file (GeoPackage), a .shp file "
        "or a folder (Shapefile)"
    )


def check_output_path(path, kind):
    """Validate an output path before any work is done.

    Parameters
    ----------
    path : str or os.PathLike
        Where the output will go.
    kind : {"vector", "raster", "json", "text", "png", "graph", "html", "svg", "pdf", "model"}
        What is written: vector ``.gpkg``/``.shp``/folder, raster
        ``.tif``/``.tiff``, ``.json``, text ``.txt``/``.csv``/``.md``,
        ``.png``, a graph ``.json``/``.graphml``, ``.html``, ``.svg``,
        ``.pdf``, a saved model ``.joblib``.

    Returns
    -------
    pathlib.Path
        The path, with ``~`` expanded.

    Raises
    ------
    OutputPathError
        Unknown suffix, missing or unwritable folder, or a folder where a
        file is expected.
    ArgumentError
        Unknown ``kind``.
    """
    if kind not in _OUTPUT_SUFFIXES:
        raise ArgumentError(f"kind={kind!r} is unknown; use one of {', '.join(_OUTPUT_SUFFIXES)}")
    p = _output_path(path)
    if kind == "vector":
        driver = vector_driver(p)
        folder_output = driver == "ESRI Shapefile" and p.suffix.lower() != ".shp"
        if folder_output and p.exists() and not p.is_dir():
            raise OutputPathError(f"{p} is a file; shapefile output needs a folder or a .shp path")
        if not folder_output and p.is_dir():
            raise OutputPathError(f"output {p} is a folder; give a file name ending in .gpkg or .shp")
    else:
        allowed = _OUTPUT_SUFFIXES[kind]
        if p.is_dir():
            raise OutputPathError(f"output {p} is a folder; give a file name ending in {' or '.join(allowed)}")
        if p.suffix.lower() not in allowed:
            raise OutputPathError(f"{kind} output {p} must end in {' or '.join(allowed)}")
    folder = p.parent
    if not folder.is_dir():
        raise OutputPathError(
            f"cannot write {p}: the folder {folder} does not exist; create it or choose another path"
        )
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputPathError(f"cannot write {p}: the folder {folder} is not writable; choose another path")
    return p


def _claim(kind, p):
    """What an output of ``kind`` at ``p`` writes: ("file", p), ("dir", p), ("prefix", folder, stem_)."""
    if kind == "vector":
        suffix = p.suffix.lower()
        if suffix == ".shp":
            return ("prefix", p.parent, p.stem + "_")
        if suffix != ".gpkg":
            return ("dir", p)
    if kind == "folder":
        return ("container", p)
    return ("file", p)


def _real(p):
    return Path(os.path.realpath(p))


def _clashes(claim, path):
    """Whether writing ``claim`` would write over (or into) ``path``."""
    what, target = claim[0], claim[1]
    if what != "prefix" and (same_file(target, path) or _real(target) == _real(path)):
        return True
    if what == "dir":
        return _real(target) in _real(path).parents
    if what == "prefix":
        rp = _real(path)
        return (rp.parent == _real(target) and rp.name.startswith(claim[2])
                and rp.suffix.lower() in _SHAPEFILE_SIDECARS)
    return False


def _shown_path(p):
    return os.fsencode(p).decode("utf-8", "backslashreplace")


def check_output_set(outputs, inputs=(), *, overwrite=None, overwrite_name="--overwrite"):
    """Refuse, before any work, outputs that would destroy an input or each other.

    Parameters
    ----------
    outputs : iterable of (str, path, str)
        ``(name, path, kind)``: the name the user gave it (``"--labels"``,
        ``"OUTPUT"``), the path, and ``"vector"`` (``.gpkg``, ``.shp`` or a
        shapefile folder), ``"folder"`` (a folder that receives several
        files) or ``"file"``.
    inputs : iterable of (str, path)
        ``(name, path)`` of every file or folder the command reads.
    overwrite : bool or None
        ``False``: refuse to replace an existing shapefile set or folder
        (``True`` allows it; ``None`` does not check).
    overwrite_name : str
        How the user says "overwrite" (for the message).

    Raises
    ------
    ArgumentError
        An output is an input (same file, also through links; a shapefile
        set or folder holding an input), two outputs are one file, or an
        existing shapefile set without ``overwrite``.
    OutputPathError
        An existing ``.gpkg`` output that is not a GeoPackage.

    Examples
    --------
    >>> check_output_set([("--labels", "a.tif", "file")], [("PLAN", "a.tif")])
    Traceback (most recent call last):
    ...
    indoortopo.errors.ArgumentError: --labels is the input PLAN (a.tif): an output may never be an input; give --labels another file name
    """
    outs = [(name, _output_path(path), kind) for name, path, kind in outputs if path is not None]
    ins = [(name, Path(os.fspath(path))) for name, path in inputs if path is not None]
    for name, p, kind in outs:
        claim = _claim(kind, p)
        for iname, ip in ins:
            if _clashes(claim, ip):
                inside = "" if _real(ip) == _real(p) else f" would write over {_shown_path(ip)}, which is"
                raise ArgumentError(
                    f"{name}{inside} is the input {iname} ({_shown_path(ip)}): an output may never "
                    f"be an input; give {name} another {'folder' if claim[0] == 'dir' else 'file'} name")
    for i, (name, p, kind) in enumerate(outs):
        for name2, p2, kind2 in outs[i + 1:]:
            if _clashes(_claim(kind, p), p2) or _clashes(_claim(kind2, p2), p):
                raise ArgumentError(
                    f"{name} and {name2} name the same file ({_shown_path(p2)}); give each "
                    "output its own file")
    for name, p, kind in outs:
        claim = _claim(kind, p)
        if claim[0] == "file" and kind == "vector":
            gpkg_contents(p)
        if overwrite is False and claim[0] in ("dir", "prefix"):
            if claim[0] == "dir":
                old = sorted(p.glob("*.shp")) if p.is_dir() else []
            else:
                old = sorted(q for q in p.parent.glob(glob.escape(claim[2]) + "*")
                             if q.suffix.lower() == ".shp")
            if old:
                names = ", ".join(q.name for q in old[:4]) + (" ..." if len(old) > 4 else "")
                where = f"the folder {_shown_path(p)}" if claim[0] == "dir" else _shown_path(p.parent)
                raise ArgumentError(
                    f"{name}: {where} already holds a shapefile set ({names}); add "
                    f"{overwrite_name} to replace it (other files in the folder are kept), or "
                    "choose another name")


def recover_outputs(paths):
    """Finish interrupted commits and remove stale temporaries where ``paths`` are written.

    Returns the messages about what was repaired (an earlier run that was
    killed while replacing its outputs); empty when there was nothing.
    """
    folders = []
    for path in paths:
        if path is None:
            continue
        p = _output_path(path)
        folders.append(p.parent)
        if p.is_dir():
            folders.append(p)
    messages, seen = [], set()
    for f in folders:
        key = os.path.realpath(f)
        if key not in seen:
            seen.add(key)
            messages += tidy(f)
    return messages


# ---------------------------------------------------------------------------
# Writers
# ---------------------------------------------------------------------------


def atomic_output(path, kind):
    """Context manager giving a temporary path that replaces ``path`` on success.

    For writers outside this module (e.g. a matplotlib figure).  The path is
    validated with :func:`check_output_path` at once (before any work); the
    temporary file has the same name inside a hidden folder beside ``path``.
    The block must create it.  If the block raises, nothing is left behind.

    Parameters
    ----------
    path : str or os.PathLike
        Final output path.
    kind : str
        As for :func:`check_output_path`.

    Returns
    -------
    context manager yielding pathlib.Path

    Examples
    --------
    >>> with atomic_output("preview.png", "png") as tmp:  # doctest: +SKIP
    ...     fig.savefig(tmp)
    """
    return atomic_path(check_output_path(path, kind))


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


def _check_layers(layers, driver, p):
    if not isinstance(layers, Mapping) or not layers:
        raise ArgumentError("layers must be a non-empty mapping of layer name -> GeoDataFrame")
    for key, gdf in layers.items():
        if not isinstance(key, str) or not _LAYER_NAME.match(key):
            raise ArgumentError(
                f"layer name {key!r} must be letters, digits, '_' or '-' (it may become a file name)"
            )
        if not (hasattr(gdf, "to_file") and hasattr(gdf, "geometry")):
            raise ArgumentError(f"layer {key!r} must be a geopandas.GeoDataFrame, got {type(gdf).__name__}")
        if driver == "ESRI Shapefile":
            geom = gdf.geometry.name
            for col in gdf.columns:
                if col == geom:
                    continue
                if len(str(col).encode("utf-8")) > 10:
                    raise OutputPathError(
                        f"field '{col}' of layer '{key}' is longer than the 10 characters a "
                        f"shapefile allows ({p}); rename it or write a .gpkg instead"
                    )


def _to_file(gdf, target, layer, driver):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*empty DataFrame.*", category=UserWarning)
        warnings.filterwarnings("ignore", message=".*'crs' was not provided.*", category=UserWarning)
        if driver == "GPKG":
            gdf.to_file(target, layer=layer, driver=driver)
        else:
            gdf.to_file(target, driver=driver)


def _check_tables(tables, descriptions, layers, driver, p):
    """Validated (tables, descriptions) of :func:`write_layers`, as dicts."""
    if not tables:
        if descriptions:
            raise ArgumentError("descriptions= describes tables; pass tables= too")
        return {}, {}
    if driver != "GPKG":
        raise OutputPathError(f"attribute tables need a GeoPackage: write {p} as a .gpkg file")
    if not isinstance(tables, Mapping):
        raise ArgumentError("tables must be a mapping of table name -> pandas.DataFrame")
    descriptions = {} if descriptions is None else descriptions
    if not isinstance(descriptions, Mapping) or not set(descriptions) <= set(tables):
        raise ArgumentError("descriptions must be a mapping of table name (one of tables) -> text")
    import pandas as pd

    for name, frame in tables.items():
        if not isinstance(name, str) or not _LAYER_NAME.match(name):
            raise ArgumentError(f"table name {name!r} must be letters, digits, '_' or '-'")
        if name in layers:
            raise ArgumentError(f"{name!r} is the name of a layer and of a table; rename one")
        if not isinstance(frame, pd.DataFrame) or any(
                c.__name__ == "GeoDataFrame" for c in type(frame).__mro__):
            raise ArgumentError(f"table {name!r} must be a pandas.DataFrame without geometry, "
                                f"got {type(frame).__name__}")
        bad = [c for c in frame.columns if not isinstance(c, str) or '"' in c or c.lower() == "fid"]
        if bad:
            raise ArgumentError(f"table {name!r} has the column(s) {', '.join(map(repr, bad))}; "
                                "column names must be text without '\"' and not 'fid'")
        if not isinstance(descriptions.get(name, ""), str):
            raise ArgumentError(f"the description of table {name!r} must be a str")
    return dict(tables), dict(descriptions)


def _write_attribute_table(gpkg, name, frame, description, p):
    """Add a non-spatial table to a GeoPackage (``data_type`` 'attributes')."""
    import sqlite3

    cols = list(frame.columns)
    types = {}
    for c in cols:
        kind = frame[c].dtype.kind
        types[c] = "INTEGER" if kind in "iub" else "REAL" if kind == "f" else "TEXT"
    rows = []
    for rec in frame.itertuples(index=False):
        row = []
        for v in rec:
            if v is None or (isinstance(v, float) and math.isnan(v)):
                row.append(None)
            elif hasattr(v, "item"):
                row.append(v.item())
            else:
                row.append(v)
        rows.append(row)
    con = sqlite3.connect(str(gpkg))
    try:
        defs = "".join(f', "{c}" {types[c]}' for c in cols)
        con.execute(f'CREATE TABLE "{name}" (fid INTEGER PRIMARY KEY AUTOINCREMENT{defs})')
        if cols:
            quoted = ", ".join(f'"{c}"' for c in cols)
            marks = ", ".join("?" for _ in cols)
            con.executemany(f'INSERT INTO "{name}" ({quoted}) VALUES ({marks})', rows)
        con.execute("INSERT INTO gpkg_contents (table_name, data_type, identifier, description, "
                    "last_change) VALUES (?, 'attributes', ?, ?, strftime('%Y-%m-%dT%H:%M:%fZ','now'))",
                    (name, name, description))
        con.commit()
    except sqlite3.Error as exc:
        raise ArgumentError(f"cannot write the table {name!r} to {p}: {exc}") from None
    finally:
        con.close()


def write_layers(path, layers, *, tables=None, descriptions=None, update=True):
    """Write vector layers to a GeoPackage or shapefiles, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        * ``x.gpkg``: one file with one layer per key.  In an existing
          GeoPackage only these layers (and tables) are replaced; every
          other layer is kept (like ``ogr2ogr -update``).
        * a folder (existing, or new without suffix whose parent exists):
          one ``<key>.shp`` set per key.
        * ``x.shp``: one ``x_<key>.shp`` set per key, beside it.
    layers : Mapping[str, geopandas.GeoDataFrame]
        Layer name -> data.  Names are letters, digits, ``_`` and ``-``.
    tables : Mapping[str, pandas.DataFrame], optional
        GeoPackage only: attribute tables (no geometry; ``data_type``
        ``attributes``) written beside the layers.  Integer and boolean
        columns become INTEGER, float REAL, anything else TEXT; NaN and
        None become NULL.
    descriptions : Mapping[str, str], optional
        Description of each table in the GeoPackage's contents.
    update : bool, default True
        GeoPackage: keep the other layers of an existing file (an existing
        ``.gpkg`` that is not a GeoPackage is refused).  ``False`` replaces
        the file as a whole: only for files the caller made itself (e.g. a
        batch's own per-plan outputs, also when found broken).

    Returns
    -------
    list of pathlib.Path
        ``[x.gpkg]`` or the ``.shp`` files, in the order of ``layers``.

    Raises
    ------
    OutputPathError
        Bad path, (shapefile) a field name longer than 10 bytes, or tables
        for shapefiles.
    ArgumentError
        Empty mapping, bad layer or table name or value.

    Notes
    -----
    Everything is written into a hidden temporary folder first and moved
    into place only when all layers succeeded (inside :func:`output_set`,
    when the whole set succeeded); stale sidecars (``.prj``, ``.cpg``,
    spatial indexes) of rewritten shapefiles are removed.  A folder is
    replaced as a unit: the new set and the other entries of the old folder
    (hard links) go into a sibling folder that is swapped in by one rename.
    An existing GeoPackage is first copied (only when it has layers that
    are not rewritten), so the old file stays whole until the new one
    replaces it.
    """
    p = check_output_path(path, "vector")
    driver = vector_driver(p)
    _check_layers(layers, driver, p)
    tables, descriptions = _check_tables(tables, descriptions, layers, driver, p)
    if driver == "GPKG":
        existing = gpkg_contents(p) if update else {}
        kept = set(existing) - set(layers) - set(tables)
        with atomic_path(p) as tmp:
            if kept:
                _copy_gpkg(p, tmp, existing, replace=set(layers) | set(tables), tables=tables)
            for key, gdf in layers.items():
                _to_file(gdf, tmp, key, driver)
            for name, frame in tables.items():
                _write_attribute_table(tmp, name, frame, descriptions.get(name, ""), p)
        return [p]
    folder, names = _shapefile_names(p, layers)
    stale = [f"{stem}{sfx}" for stem in names.values() for sfx in _SHAPEFILE_SIDECARS]
    unit = atomic_files(folder, stale_names=stale) if p.suffix.lower() == ".shp" else \
        atomic_folder(folder, stale_names=stale)
    with unit as tmpdir:
        for key, gdf in layers.items():
            _to_file(gdf, tmpdir / f"{names[key]}.shp", key, driver)
    return [folder / f"{names[key]}.shp" for key in layers]


def _shapefile_names(p, layers):
    """(folder, {layer: file stem}) of a shapefile output ``p`` (a folder or ``x.shp``)."""
    if p.suffix.lower() == ".shp":
        return p.parent, {key: f"{p.stem}_{key}" for key in layers}
    return p, {key: key for key in layers}


def gpkg_contents(path):
    """``{table name: data_type}`` of an existing GeoPackage (``{}`` if ``path`` does not exist).

    Raises
    ------
    OutputPathError
        ``path`` exists but is not a GeoPackage, or another program has
        unsaved changes in it (a ``-wal`` file beside it).
    """
    import sqlite3

    p = Path(path)
    if not os.path.lexists(p) or (p.is_file() and p.stat().st_size == 0):
        return {}  # nothing to keep (an empty file: e.g. made by a "save as" dialog)
    shown = os.fsencode(p).decode("utf-8", "backslashreplace")
    wal = p.with_name(p.name + "-wal")
    if wal.is_file() and wal.stat().st_size > 0:
        raise OutputPathError(
            f"{shown} is open in another program (QGIS?) with unsaved changes ({wal.name} "
            "exists); close it there and run again, or write to another file")
    if not p.is_file():
        raise OutputPathError(f"output {shown} exists and is not a file; choose another name")
    try:
        con = sqlite3.connect(_ro_uri(p), uri=True)
        try:
            rows = con.execute("SELECT table_name, data_type FROM gpkg_contents").fetchall()
        finally:
            con.close()
    except sqlite3.Error as exc:
        raise OutputPathError(
            f"output {shown} exists and is not a GeoPackage ({exc}); indoortopo adds its layers "
            "to an existing GeoPackage and never deletes a file it did not make: move or delete "
            "it yourself, or choose another name") from None
    return {str(name): str(kind) for name, kind in rows}


def _ro_uri(p):
    return p.resolve().as_uri() + "?mode=ro"


def _copy_gpkg(p, tmp, existing, *, replace, tables):
    """Copy GeoPackage ``p`` to ``tmp`` (a consistent snapshot) for its layers to be replaced.

    Attribute tables named in ``replace`` are dropped from the copy; feature
    layers are replaced by the driver when written again.
    """
    import sqlite3

    clash = sorted(n for n in tables if existing.get(n) == "features")
    if clash:
        raise OutputPathError(f"{p} holds a feature layer {clash[0]!r}, which this would replace "
                              "by a table; write to another GeoPackage")
    with write_errors(p):
        src = sqlite3.connect(_ro_uri(p), uri=True)
        dst = sqlite3.connect(str(tmp))
        try:
            src.backup(dst)
            for name in sorted(replace):
                if existing.get(name) == "attributes":
                    dst.execute(f'DROP TABLE IF EXISTS "{name}"')
                    dst.execute("DELETE FROM gpkg_contents WHERE table_name = ?", (name,))
            dst.commit()
        finally:
            src.close()
            dst.close()


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def write_json(path, obj):
    """Write ``obj`` as UTF-8 JSON (indent 2) atomically.

    numpy scalars and arrays, paths and sets are converted; NaN and
    infinity are refused (JSON has no such values).

    Returns
    -------
    pathlib.Path
    """
    p = check_output_path(path, "json")
    try:
        text = json.dumps(obj, indent=2, ensure_ascii=False, allow_nan=False, default=_json_default)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(
            f"cannot write {p} as JSON: {exc}; convert the value (NaN/infinity to None)"
        ) from None
    with atomic_path(p) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text + "\n")
    return p


def write_text(path, text, *, kind="text"):
    """Write a string as UTF-8 text atomically (line endings kept as given).

    ``kind`` is the output kind checked by :func:`check_output_path`
    (``"text"``; ``"graph"`` for GraphML).

    Returns
    -------
    pathlib.Path
    """
    p = check_output_path(path, kind)
    if not isinstance(text, str):
        raise ArgumentError(f"text must be a str, got {type(text).__name__}")
    with atomic_path(p) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
    return p


def write_graph(path, graph):
    """Write a graph (e.g. a :class:`~indoortopo.tree.ComponentTree`) as JSON or GraphML.

    The suffix decides: ``.json`` writes ``graph.to_dict()``, ``.graphml``
    writes ``graph.to_graphml()``.  Atomic like every writer here.

    Returns
    -------
    pathlib.Path
    """
    p = check_output_path(path, "graph")
    if p.suffix.lower() == ".graphml":
        return write_text(p, graph.to_graphml(), kind="graph")
    return write_json(p, graph.to_dict())
