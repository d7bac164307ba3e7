"""Cleaning a free-space mask before segmenting it.

Scanned and robot-made maps have speckle: single blocked pixels inside
rooms, a few free pixels inside walls, and small gaps in walls.  Furnished
plans draw chairs and pillars as small blocked blobs.  Each of these makes
small kernels, and so spurious rooms or doors.  The steps here remove them;
sizes are in metres (or square metres) through the plan's ``pixel_size`` so
that the same defaults work at every resolution.

All functions take a (rows, cols) boolean mask (True = walkable) and return
a new one; the input is not changed.
"""

import numpy as np

from . import _runs
from .. import _validate
from ..errors import ArgumentError

__all__ = ["remove_specks", "close_gaps", "clean_free", "SPECK_AREA_M2", "GAP_WIDTH_M"]

#: Default largest speck removed by :func:`remove_specks`, in square metres.
SPECK_AREA_M2 = 0.25

#: Default widest wall gap closed by :func:`close_gaps`, in metres.
GAP_WIDTH_M = 0.15

_EIGHT = np.ones((3, 3), dtype=bool)


def _positive(value, name, unit):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ArgumentError(f"{name} must be a number of {unit} >= 0, got {value!r}")
    value = float(value)
    if not value >= 0 or value == float("inf"):
        raise ArgumentError(f"{name} must be a finite number of {unit} >= 0, got {value!r}")
    return value


def _pixel_size(pixel_size):
    if isinstance(pixel_size, (bool, np.bool_)) or not isinstance(
        pixel_size, (int, float, np.integer, np.floating)
    ):
        raise ArgumentError(
            f"pixel_size must be the size of a pixel in metres (a number > 0), got {pixel_size!r}; "
            "use Floorplan.pixel_size or the resolution of the scan (e.g. 0.05)"
        )
    value = float(pixel_size)
    if not (value > 0 and value != float("inf")):
        raise ArgumentError(f"pixel_size must be a finite number of metres > 0, got {pixel_size!r}")
    return value


def _small_components(mask, max_pixels, *, keep_edge, value=True):
    """Pixels of the 8-connected components of ``mask == value`` of at most ``max_pixels`` pixels.

    With ``keep_edge``, components that touch the image edge are not small.
    ``value=False`` finds small components of the False pixels (blocked
    specks of a free mask) without inverting ``mask``.  See
    :func:`._runs.small_components`.
    """
    mask = np.ascontiguousarray(mask, dtype=bool)
    limit = _limit(max_pixels, mask.shape)
    if limit == 0:
        return np.zeros(mask.shape, dtype=bool)
    return _runs.small_components(mask, limit, value=bool(value), keep_edge=keep_edge)


def _limit(max_pixels, shape):
    """Largest small component in whole pixels, for a limit in (fractional) pixels and a mask shape."""
    return int(min(max(np.floor(max_pixels), 0), shape[0] * shape[1]))


def _speck_pixels(pixel_size, max_area_m2):
    """Largest speck in pixels (a float) for an area in square metres, both validated."""
    size = _pixel_size(pixel_size)
    # (1 + 1e-9): 0.04 m2 at 0.1 m is 4 pixels, not 3.9999999999999996
    return _positive(max_area_m2, "max_area_m2", "square metres") / (size * size) * (1 + 1e-9)


def _blocked_specks(free, *, pixel_size, max_area_m2):
    """Blocked specks of a (validated) free mask: the pixels :func:`remove_specks` makes free."""
    return _small_components(free, _speck_pixels(pixel_size, max_area_m2), keep_edge=True, value=False)


def remove_specks(free, *, pixel_size, max_area_m2=SPECK_AREA_M2, blocked=True, walkable=True):
    """Remove blocked and free specks smaller than an area.

    Parameters
    ----------
    free : array_like of bool, shape (rows, cols)
        True where walkable.
    pixel_size : float
        Side of a pixel in metres.
    max_area_m2 : float, default 0.25
        Largest speck removed, in square metres (0.25 m² is 100 pixels at
        0.05 m per pixel: a chair, a pillar, a cluster of sensor noise).
        Raise it to also drop tables; lower it if thin free-standing wall
        pieces disappear.
    blocked : bool, default True
        Make blocked specks free: blocked 8-connected components of at most
        ``max_area_m2`` that do not touch the image edge.
    walkable : bool, default True
        Make free specks blocked: free 8-connected components of at most
        ``max_area_m2`` (unknown pixels seen as free inside walls or
        outside the building).

    Returns
    -------
    ndarray of bool, shape (rows, cols)

    Raises
    ------
    ArgumentError
        ``pixel_size`` or ``max_area_m2`` is not a positive number.
    FloorplanError
        ``free`` is not a 2-D boolean mask with a free pixel.

    Notes
    -----
    Both passes label the original mask, so a blocked speck inside a free
    speck is judged on its own.  If removing free specks would leave no free
    pixel, they are kept.  Cost: two scans of the mask (the runs of pixels
    of each row, joined into components where they touch).

    Examples
    --------
    >>> import numpy as np
    >>> free = np.zeros((9, 9), dtype=bool)
    >>> free[1:6, 1:6] = True
    >>> free[3, 3] = False      # one blocked pixel inside the room
    >>> free[8, 8] = True       # one stray free pixel in the wall
    >>> out = remove_specks(free, pixel_size=0.05, max_area_m2=0.01)
    >>> bool(out[3, 3]), bool(out[8, 8]), int(out.sum())
    (True, False, 25)
    """
    free = _validate.free_mask(free)
    max_pixels = _speck_pixels(pixel_size, max_area_m2)
    out = free.copy()
    if blocked:
        out |= _small_components(free, max_pixels, keep_edge=True, value=False)
    if walkable:
        drop = _small_components(free, max_pixels, keep_edge=False)
        if (out & ~drop).any():
            out &= ~drop
    return out


def close_gaps(free, *, pixel_size, max_width_m=GAP_WIDTH_M):
    """Close gaps in walls narrower than a width.

    Parameters
    ----------
    free : array_like of bool, shape (rows, cols)
        True where walkable.
    pixel_size : float
        Side of a pixel in metres.
    max_width_m : float, default 0.15
        Widest gap closed, in metres.  Gaps in scanned walls are a few
        pixels wide; doors are 0.7 m or more.  Keep it well below the
        narrowest door, which would otherwise be closed too.

    Returns
    -------
    ndarray of bool, shape (rows, cols)

    Raises
    ------
    ArgumentError
        ``pixel_size`` or ``max_width_m`` is not a positive number.
    FloorplanError
        ``free`` is not a 2-D boolean mask with a free pixel.

    Notes
    -----
    A morphological closing of the blocked pixels with the square of side
    ``2 r + 1``, ``r = floor(max_width_m / pixel_size / 2)``: every free
    passage at most ``2 r`` pixels wide between blocked pixels is blocked,
    wider free space is not changed.  The image edge counts as blocked.  With
    ``r = 0`` (a width below two pixels) the mask is returned unchanged.  If
    closing would leave no free pixel the input is returned.

    Examples
    --------
    >>> import numpy as np
    >>> free = np.ones((7, 9), dtype=bool)
    >>> free[:, 4] = False
    >>> free[3, 4] = True       # a one-pixel gap in the wall
    >>> bool(close_gaps(free, pixel_size=0.05, max_width_m=0.1)[3, 4])
    False
    """
    free = _validate.free_mask(free)
    size = _pixel_size(pixel_size)
    r = int(_positive(max_width_m, "max_width_m", "metres") / size * (1 + 1e-9) // 2)
    if r == 0:
        return free.copy()
    blocked = np.pad(~free, r + 1, constant_values=True)
    from scipy import ndimage  # only here: the rooms job imports this module but not this step

    closed = ndimage.binary_erosion(
        ndimage.binary_dilation(blocked, structure=_EIGHT, iterations=r),
        structure=_EIGHT, iterations=r, border_value=1,
    )
    out = ~closed[r + 1:-r - 1, r + 1:-r - 1] & free
    return out if out.any() else free.copy()


def clean_free(free, *, pixel_size, max_area_m2=SPECK_AREA_M2, max_gap_m=None):
    """Remove specks and, if asked, close wall gaps: the usual cleaning of a robot map.

    Parameters
    ----------
    free : array_like of bool, shape (rows, cols)
    pixel_size : float
        Side of a pixel in metres.
    max_area_m2 : float or None, default 0.25
        See :func:`remove_specks`; ``None`` skips that step.
    max_gap_m : float or None, default None
        See :func:`close_gaps` (e.g. 0.15); ``None`` skips that step.

    Returns
    -------
    ndarray of bool, shape (rows, cols)

    Examples
    --------
    >>> import numpy as np
    >>> free = np.zeros((6, 6), dtype=bool); free[1:5, 1:5] = True; free[2, 2] = False
    >>> bool(clean_free(free, pixel_size=0.1)[2, 2])
    True
    """
    out = _validate.free_mask(free)
    if max_gap_m is not None:
        out = close_gaps(out, pixel_size=pixel_size, max_width_m=max_gap_m)
    if max_area_m2 is not None:
        out = remove_specks(out, pixel_size=pixel_size, max_area_m2=max_area_m2)
    return out
