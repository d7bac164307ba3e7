"""Reprojecting a floor plan onto another plan's grid, for buildings.

A building's floors must share one frame.  A floor in another CRS than the
first floor is resampled onto the first floor's grid (its transform, shape
and CRS) by :func:`onto_grid`: GDAL's warper (``rasterio.warp.reproject``)
with nearest-neighbour resampling, so the result is again a walkable mask
and nothing is blended; pixels outside the source raster are blocked.  No
file is read or written here (that stays in :mod:`indoortopo.io`).

Resampling must not destroy what the toolkit measures: a plan drawn at 5 cm
and sampled onto a 50 cm grid loses its doors and thin walls.  So a floor
whose pixels are more than :data:`MAX_COARSENING` times smaller (in side
length) than the grid's is refused, and so is a floor of which less than
:data:`MIN_KEPT` of the walkable area lies on the grid.  A coarser floor is
accepted: nearest-neighbour upsampling keeps its topology.
"""

import math
from dataclasses import dataclass

import numpy as np
from rasterio.crs import CRS
from rasterio.enums import Resampling
from rasterio.warp import reproject

from ..errors import FloorplanError
from ..io import Floorplan

__all__ = []

#: Largest ratio of the target grid's pixel side to the floor's own pixel side
#: (both measured in the target CRS at the floor's centre) that is resampled.
MAX_COARSENING = 2.0

#: Smallest share of a floor's walkable area that must land on the target grid.
MIN_KEPT = 0.5

# Points per side of the lattice of pixel centres used to test the transformation.
_LATTICE = 9


@dataclass(frozen=True, eq=False)
class Aligned:
    """A floor plan resampled onto a target grid.

    Attributes
    ----------
    plan : Floorplan
        The target grid's shape, transform and CRS; ``source`` is the
        original source followed by what was done.
    note : str
        One sentence for ``building validate``: the two CRSs and pixel sizes.
    lost : float
        Share (0..1) of the walkable area that lies outside the target
        raster and was cut off.
    lost_pixels : int
        The same as a number of the floor's own pixels.
    """

    plan: Floorplan
    note: str
    lost: float
    lost_pixels: int


def crs_name(crs):
    """``EPSG:nnnn``, the CRS's name, or ``no CRS``."""
    if crs is None:
        return "no CRS"
    try:
        c = CRS.from_user_input(crs)
    except Exception:  # noqa: BLE001 - any unparsable WKT
        return "an unreadable CRS"
    epsg = c.to_epsg()
    if epsg:
        return f"EPSG:{epsg}"
    import pyproj
    return repr(pyproj.CRS.from_wkt(c.to_wkt()).name)


def percent(share):
    """A share (0..1) as a short percentage: ``20%``, ``0.5%``, ``less than 0.01%``."""
    pct = 100 * share
    return f"{pct:.2g}%" if pct >= 0.01 else "less than 0.01%"


def _size(value, unit):
    """``value`` map units as text; ``unit`` is metres per map unit (float) or the unit's name."""
    if isinstance(unit, float):
        return f"{value * unit:.3g} m"
    return f"{value:.3g} {unit}"


def onto_grid(plan, target, *, floor, target_floor):
    """Resample ``plan`` onto the grid of ``target`` (nearest neighbour).

    Parameters
    ----------
    plan, target : Floorplan
        Both with a CRS; ``target`` gives the grid (transform, shape, CRS).
    floor, target_floor : str
        Floor ids, for the messages.

    Returns
    -------
    Aligned

    Raises
    ------
    FloorplanError
        There is no transformation between the CRSs, the floor does not
        overlap the grid (or less than :data:`MIN_KEPT` of its walkable area
        does), or the grid is more than :data:`MAX_COARSENING` times coarser
        than the floor.
    """
    import pyproj

    src_name, dst_name = crs_name(plan.crs), crs_name(target.crs)
    pair = (f"floor {floor!r} is in {src_name} and floor {target_floor!r} (the first floor, which sets "
            f"the building's CRS and grid) is in {dst_name}")
    fix_crs = (f"check the CRS of the raster of floor {floor!r}, or reproject it into {dst_name} yourself "
               f"(e.g. gdalwarp -t_srs {dst_name if dst_name.startswith('EPSG:') else '<CRS>'})")
    try:
        src_crs, dst_crs = pyproj.CRS.from_wkt(plan.crs), pyproj.CRS.from_wkt(target.crs)
        transformer = pyproj.Transformer.from_crs(src_crs, dst_crs, always_xy=True)
    except pyproj.exceptions.ProjError as exc:
        raise FloorplanError(
            f"{pair}, and there is no transformation between them ({exc}); the floors cannot be "
            f"aligned: {fix_crs}") from None

    rows, cols = plan.shape
    # A lattice of points over the whole raster (corners included), plus unit steps at its centre.
    rr, cc = np.meshgrid(np.linspace(0, rows, _LATTICE), np.linspace(0, cols, _LATTICE), indexing="ij")
    rc = np.concatenate([np.stack([rr.ravel(), cc.ravel()], axis=1),
                         [[rows / 2, cols / 2], [rows / 2, cols / 2 + 1], [rows / 2 + 1, cols / 2]]])
    a, b, c, d, e, f = plan.transform[:6]
    xs, ys = a * rc[:, 1] + b * rc[:, 0] + c, d * rc[:, 1] + e * rc[:, 0] + f
    try:
        tx, ty = transformer.transform(xs, ys)
    except pyproj.exceptions.ProjError as exc:
        tx = ty = None
        detail = str(exc)
    else:
        tx, ty = np.asarray(tx, float), np.asarray(ty, float)
        detail = "the points fall outside the area where the transformation is defined"
    if tx is None or not (np.isfinite(tx).all() and np.isfinite(ty).all()):
        raise FloorplanError(
            f"{pair}, and the raster of floor {floor!r} cannot be transformed into {dst_name} ({detail}); "
            f"the floors cannot be aligned: {fix_crs}")

    # Pixel sides in the target CRS: the floor's own (from its pixel area at its
    # centre, so rotation and unequal axes do not matter) and the grid's.
    u = np.array([tx[-2] - tx[-3], ty[-2] - ty[-3]])
    v = np.array([tx[-1] - tx[-3], ty[-1] - ty[-3]])
    src_side = math.sqrt(abs(u[0] * v[1] - u[1] * v[0]))
    dst_side = math.sqrt(abs(target.transform.determinant))
    tw, th = target.pixel_size
    metres = target.metres_per_pixel
    if metres:
        unit = metres / (0.5 * (tw + th))
    else:
        axes = dst_crs.axis_info
        unit = f"{axes[0].unit_name}s" if axes and axes[0].unit_name else "map units"
    ratio = dst_side / src_side if src_side > 0 else math.inf

    # Which of the floor's pixels lie on the target raster: the target's
    # footprint resampled onto the floor's own grid.
    src_rio, dst_rio = CRS.from_wkt(plan.crs), CRS.from_wkt(target.crs)
    covered = np.zeros(plan.shape, dtype=np.uint8)
    _reproject(np.ones(target.shape, dtype=np.uint8), covered, target.transform, dst_rio,
               plan.transform, src_rio, pair, fix_crs)
    n_free = int(np.count_nonzero(plan.free))
    n_kept = int(np.count_nonzero(plan.free & covered.view(np.bool_)))
    del covered
    kept = n_kept / n_free
    if n_kept == 0:
        t0 = target.transform
        trc = np.array([[0, 0], [0, target.shape[1]], [target.shape[0], 0], list(target.shape)], float)
        gx = t0.a * trc[:, 1] + t0.b * trc[:, 0] + t0.c
        gy = t0.d * trc[:, 1] + t0.e * trc[:, 0] + t0.f
        raise FloorplanError(
            f"{pair}; reprojected into {dst_name}, floor {floor!r} (x {tx[:-3].min():.10g}..{tx[:-3].max():.10g}, "
            f"y {ty[:-3].min():.10g}..{ty[:-3].max():.10g}) does not overlap floor {target_floor!r} "
            f"(x {gx.min():.10g}..{gx.max():.10g}, y {gy.min():.10g}..{gy.max():.10g}); the floors cannot "
            f"be aligned: {fix_crs}")
    if kept < MIN_KEPT:
        raise FloorplanError(
            f"{pair}; reprojected into {dst_name}, only {100 * kept:.1f}% of the walkable "
            f"area of floor {floor!r} lies on the raster of floor {target_floor!r} (at least {100 * MIN_KEPT:.0f}% must); the "
            f"floors cannot be aligned: {fix_crs}, or extend the raster of floor {target_floor!r} to cover "
            "the whole building")
    if ratio > MAX_COARSENING:
        raise FloorplanError(
            f"{pair}; the pixels of floor {floor!r} are about {_size(src_side, unit)} and the grid "
            f"of floor {target_floor!r} has {_size(dst_side, unit)} pixels, {ratio:.3g} times "
            f"coarser (at most {MAX_COARSENING:g} is resampled): resampling would close doors and "
            f"open thin walls.  Reproject floor {floor!r} into {dst_name} at its own resolution "
            f"yourself (e.g. gdalwarp -t_srs {dst_name if dst_name.startswith('EPSG:') else '<CRS>'} "
            f"-tr {src_side:.6g} {src_side:.6g}); floors in one CRS keep their own grids")

    out = np.zeros(target.shape, dtype=np.uint8)
    _reproject(plan.free.view(np.uint8), out, plan.transform, src_rio, target.transform, dst_rio,
               pair, fix_crs)
    free = out != 0
    del out
    if not free.any():  # pragma: no cover - the coverage check above makes this unlikely
        raise FloorplanError(
            f"{pair}; reprojected onto the grid of floor {target_floor!r}, floor {floor!r} has no walkable "
            f"pixel left; the floors cannot be aligned: {fix_crs}")
    what = (f"reprojected from {src_name} onto the grid of floor {target_floor!r} ({dst_name}, "
            f"{target.shape[0]} x {target.shape[1]} pixels), nearest neighbour")
    note = (f"{what}: its pixels of about {_size(src_side, unit)} became pixels of "
            f"{_size(dst_side, unit)}")
    if n_kept < n_free:
        note += f"; {percent(1 - kept)} of its walkable area lies outside and was cut off"
    aligned = Floorplan(free, target.transform, target.crs, f"{plan.source}; {what}")
    return Aligned(aligned, note, 1.0 - kept, n_free - n_kept)


def _reproject(source, destination, src_transform, src_crs, dst_transform, dst_crs, pair, fix):
    try:
        reproject(source, destination, src_transform=src_transform, src_crs=src_crs,
                  dst_transform=dst_transform, dst_crs=dst_crs, resampling=Resampling.nearest,
                  src_nodata=None, dst_nodata=None)
    except Exception as exc:  # noqa: BLE001 - GDAL raises CPLE_* errors outside rasterio.errors
        raise FloorplanError(f"{pair}, and GDAL cannot reproject between them ({exc}); the floors "
                             f"cannot be aligned: {fix}") from None
