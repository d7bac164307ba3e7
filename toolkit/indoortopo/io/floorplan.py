"""Reading floorplans: GDAL rasters, PNG/JPEG/... with world files, ROS ``map_server`` YAML, Moving AI ``.map``.

Owns the :class:`Floorplan` (boolean free mask, affine transform, CRS),
binarisation (threshold, invert, unknown greys), CRS and transform checks
(:func:`with_crs`, the geographic-CRS refusal), :func:`read_floorplan`,
:func:`floorplan_from_array` and :func:`plan_shape` (the raster size from the
headers only).
"""

import math
import os
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine
from rasterio.crs import CRS
from rasterio.enums import ColorInterp, MaskFlags
from rasterio.errors import CRSError, NotGeoreferencedWarning, RasterioError, RasterioIOError

from ..errors import Arg, ArgumentError, BandError, FloorplanError, FormatError, InputFileError, Message
from .formats import existing_path, finite_number, read_yaml, short_repr
from .memory import memory_check


#: Working memory per pixel assumed by :func:`read_floorplan` (bytes).
READ_BYTES_PER_PIXEL = 40
# rasterio 1.3's RasterioIOError does not derive from RasterioError.
RASTERIO_ERRORS = (RasterioError, RasterioIOError)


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
# Default free threshold for 8-bit grey; 16-bit data scale it to 250/255 of
# the dtype maximum (65535 * 250 / 255 = 64250 exactly).
_DEFAULT_THRESHOLD = {np.dtype(np.uint8): 250, np.dtype(np.uint16): 64250}

_MOVINGAI_FREE = b".GS"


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


def _check_pixel_size(pixel_size):
    if pixel_size is None:
        return None
    if isinstance(pixel_size, bool) or not isinstance(pixel_size, (int, float, np.integer, np.floating)):
        raise ArgumentError(Message(
            Arg("pixel_size", bare=True), f" must be a positive number (map units per pixel), got {pixel_size!r}"))
    value = float(pixel_size)
    if not math.isfinite(value) or value <= 0:
        raise ArgumentError(Message(
            Arg("pixel_size", bare=True), f" must be a positive number (map units per pixel), got {pixel_size!r}"))
    return value


def _check_threshold(free_threshold):
    if free_threshold is None:
        return None
    if isinstance(free_threshold, bool) or not isinstance(
        free_threshold, (int, float, np.integer, np.floating)
    ):
        raise ArgumentError(Message(Arg("free_threshold", bare=True), f" must be a number, got {free_threshold!r}"))
    if not math.isfinite(float(free_threshold)):
        raise ArgumentError(Message(Arg("free_threshold", bare=True), f" must be finite, got {free_threshold!r}"))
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
            Message(f"{name} is a floating-point raster (e.g. a DEM); pass ", Arg("free_threshold"),
                    " if it really is a floorplan")
        )
    if not np.issubdtype(grey.dtype, np.integer):
        raise error(f"{name} has {grey.dtype} values, which cannot be a floorplan")
    if grey.size and int(grey.min()) >= 0 and int(grey.max()) <= 1:
        return grey != 0, "0/1 mask, nonzero = free"
    default = _DEFAULT_THRESHOLD.get(grey.dtype)
    if default is None:
        raise error(
            Message(f"{name} has {grey.dtype} values and there is no default threshold for them; "
                    "pass ", Arg("free_threshold"), " (pixels with grey >= it are free)")
        )
    return grey >= default, _threshold_desc(default)


def _threshold_desc(value):
    return Arg("free_threshold", value, fmt="g")


def _finish(free, valid, invert, *, name, threshold_desc, allow_all_free):
    """Apply invert and the validity mask, check the result is a usable plan."""
    if invert:
        np.logical_not(free, out=free)
    if valid is not None:
        free &= valid
    free = np.ascontiguousarray(free, dtype=bool)
    if not free.any():
        raise FloorplanError(Message(
            f"{name} has no free pixel with ", threshold_desc, "; check the threshold or try ",
            Arg("invert", not invert)))
    if not allow_all_free and free.all():
        raise FloorplanError(Message(
            f"{name}: every pixel is free with ", threshold_desc, "; try ", Arg("invert", not invert),
            "" if invert else " (dark floor on light walls?)", ", raise ", Arg("free_threshold"),
            ", or the image has no walls"))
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
    return read_floorplan_any_crs(path, band=band, free_threshold=free_threshold, invert=invert,
                           pixel_size=pixel_size, unknown=unknown, geographic_ok=False)


def read_floorplan_any_crs(path, *, band, free_threshold, invert, pixel_size, unknown="auto", geographic_ok):
    """:func:`read_floorplan`; ``geographic_ok=True`` keeps a plan in a geographic CRS.

    (A building reprojects such a floor onto its first floor's grid.)
    """
    p = _input_path(path)
    free_threshold = _check_threshold(free_threshold)
    invert = _check_invert(invert)
    pixel_size = _check_pixel_size(pixel_size)
    unknown = _check_unknown(unknown)
    if band is not None and (isinstance(band, bool) or not isinstance(band, (int, np.integer))):
        raise ArgumentError(Message(Arg("band", bare=True), f" must be a 1-based band number (int), got {band!r}"))
    suffix = p.suffix.lower()
    if suffix in (".yaml", ".yml"):
        for value, option in ((band, "band"), (free_threshold, "free_threshold"), (pixel_size, "pixel_size")):
            if value is not None:
                raise ArgumentError(Message(
                    Arg(option), f" does not apply to the ROS map YAML {p}: its resolution, "
                    "negate and free_thresh decide; remove the option"))
        _no_unknown_grey(unknown, f"the ROS map YAML {p}: its occupied_thresh and free_thresh decide "
                                  "which pixels are unknown")
        plan = _read_ros_yaml(p, invert)
        return plan if unknown is not None else replace(plan, unknown=None)
    if suffix == ".map" and _looks_like_movingai(p):
        for value, option in ((band, "band"), (free_threshold, "free_threshold")):
            if value is not None:
                raise ArgumentError(Message(
                    Arg(option), f" does not apply to the Moving AI map {p}; remove the option"))
        _no_unknown_grey(unknown, f"the Moving AI map {p}: its cells are free or blocked, none unknown")
        return _read_movingai(p, invert, pixel_size)
    plan = _read_raster(p, band, free_threshold, invert, pixel_size, unknown)
    problem = None if geographic_ok else geographic_problem(plan, f"floorplan {p}")
    if problem:
        raise FloorplanError(problem)
    return plan


def _no_unknown_grey(unknown, what):
    """Refuse unknown grey values for a plan whose format has no grey (ROS YAML, Moving AI)."""
    if unknown not in ("auto", None):
        raise ArgumentError(Message(
            Arg("unknown", "/".join(map(str, unknown))), f" does not apply to {what}; remove the option"))


def plan_shape(path):
    """``(rows, cols)`` of a floorplan file from its header only, without reading the pixels.

    The header is checked as strictly as :func:`read_floorplan` checks it:
    a ROS map YAML must have every key right and name an existing image
    (whose raster header gives the size), a Moving AI map must have a
    complete ``type``/``height``/``width``/``map`` header.

    Raises
    ------
    InputFileError, FormatError
        As :func:`read_floorplan` for a missing file or a bad header.

    Examples
    --------
    >>> plan_shape("no-such-plan.tif")
    Traceback (most recent call last):
    ...
    indoortopo.errors.InputFileError: floorplan file no-such-plan.tif does not exist
    """
    p = _input_path(path)
    suffix = p.suffix.lower()
    if suffix in (".yaml", ".yml"):
        p = _ros_header(p)[0]
    elif suffix == ".map" and _looks_like_movingai(p):
        with open(p, "rb") as fh:
            rows, cols, _ = _movingai_header(p, fh)
        return rows, cols
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the reader reports them; this is a probe
        with OpenRaster(p) as opened:
            return opened.ds.height, opened.ds.width


def ros_map_image(path):
    """The image a ROS map YAML names (beside the YAML when relative), or None if it names none.

    Only the ``image`` key is read (a non-empty string); the other keys are
    checked where the plan is read (:func:`read_floorplan`, :func:`plan_shape`).

    Raises
    ------
    InputFileError, FormatError
        The YAML is missing or unreadable.
    """
    p = Path(os.fspath(path)).expanduser()
    image = (read_yaml(p, what="ROS map YAML") or {}).get("image")
    if not isinstance(image, str) or not image:
        return None
    return p.parent / image


def geographic_problem(plan, name):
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


class OpenRaster:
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
            except RASTERIO_ERRORS as exc:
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
            raise BandError(Message(Arg("band", band), f" is out of range: raster {p} has {count} band(s) (1..{count})"))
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
            raise BandError(Message(
                f"raster {p} has {count} bands with colour interpretation ({names}), not "
                f"{'/'.join(ci.name for ci in expected[count])}; pass ", Arg("band", "K"), f" (1..{count})"))
        return list(range(1, count + 1)), {2: "grey+alpha", 3: "rgb", 4: "rgba"}[count]
    raise BandError(Message(f"raster {p} has {count} bands; pass ", Arg("band", "K"), f" (1..{count})"))


def raster_palette(ds):
    """Band 1's colour table as {index: (r, g, b, a)}, or None."""
    try:
        return ds.colormap(1)
    except ValueError:
        return None


def _read_raster(p, band, free_threshold, invert, pixel_size, unknown=None):
    with OpenRaster(p) as opened:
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
                raise ArgumentError(Message(
                    Arg("pixel_size", pixel_size, fmt="g"), f" conflicts with the georeferencing of {p} "
                    f"(pixel size {math.hypot(transform.a, transform.d):g}); remove ", Arg("pixel_size"))
                )
            transform = _local_transform(ds.height, pixel_size)
        memory_check((ds.height, ds.width), READ_BYTES_PER_PIXEL, what=f"reading {p}")

        try:
            data = ds.read(indexes)
            palette = raster_palette(ds) if mode == "palette" else None
            valid = None
            if mode == "band":
                if ds.mask_flag_enums[indexes[0] - 1] != [MaskFlags.all_valid]:
                    valid = ds.read_masks(indexes[0]) != 0
            elif any(flags != [MaskFlags.all_valid] for flags in ds.mask_flag_enums):
                valid = ds.dataset_mask() != 0
        except RASTERIO_ERRORS as exc:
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
    return Floorplan(free, transform, crs, ", ".join(map(str, parts)) + ")", unknown)


def _ros_header(p):
    """The checked keys of ROS map YAML ``p`` (the image must exist); no pixel is read.

    Returns (image path, resolution, free_thresh, occupied_thresh, negate, (ox, oy, yaw), mode).
    """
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
    return img, resolution, free_thresh, occupied_thresh, negate, (ox, oy, yaw), mode


def _read_ros_yaml(p, invert):
    img, resolution, free_thresh, occupied_thresh, negate, (ox, oy, yaw), mode = _ros_header(p)
    with OpenRaster(img) as opened:
        ds = opened.ds
        rows, cols = ds.height, ds.width
        memory_check((rows, cols), READ_BYTES_PER_PIXEL, what=f"reading {img}")
        try:
            data = ds.read()
            palette = raster_palette(ds) if ds.count == 1 and ds.colorinterp[0] == ColorInterp.palette else None
        except RASTERIO_ERRORS as exc:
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


def _movingai_header(p, fh):
    """Parse the header of Moving AI map ``p`` from ``fh`` up to its ``map`` line.

    Returns (rows, cols, number of lines read).
    """
    header = {}
    lineno = 0

    def next_line():
        nonlocal lineno
        lineno += 1
        return fh.readline()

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
    return rows, cols, lineno


def _read_movingai(p, invert, pixel_size):
    with open(p, "rb") as fh:
        rows, cols, lineno = _movingai_header(p, fh)

        def next_line():
            nonlocal lineno
            line = fh.readline()
            lineno += 1
            return line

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
