"""The contraction pyramid: heights, degrees and threshold-connected components.

Free pixels form an 8-connected grid graph.  A *border* pixel has fewer than
8 free neighbours (the image edge counts as blocked).  Layer 0 is the free
space; layer k+1 is layer k without its border pixels.  The *height* of a
pixel is the number of layers it belongs to, which equals its chessboard
distance to the nearest blocked pixel, so layer ``tau`` is ``height > tau``.
"""

from dataclasses import dataclass, field
from functools import cached_property

import numba
import numpy as np

from . import _kernels
from .. import _validate

__all__ = ["Pyramid", "Components", "contraction_pyramid", "height_map", "degree_map",
           "threshold_components"]

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True, eq=False)
class Components:
    """Threshold-connected components of one layer.

    Attributes
    ----------
    labels : ndarray of int32, shape (rows, cols)
        Component id 1..count of every pixel of layer ``tau``, 0 elsewhere.
    count : int
        Number of components.
    tau : int
        The layer index: the components are those of ``height > tau``.
    """

    labels: np.ndarray
    count: int
    tau: int


@dataclass(frozen=True, eq=False)
class Pyramid:
    """The contraction pyramid of a free-space mask.

    Attributes
    ----------
    free : ndarray of bool, shape (rows, cols)
        True where the plan is walkable.
    height : ndarray of int32, shape (rows, cols)
        Number of layers each pixel survives (0 on blocked pixels), computed
        on first use (a job that segments a cut plan, ``openings=True``, may
        never need the plan's own).
    levels : int
        Number of non-empty layers, ``height.max()`` (computed on first use).
    """

    free: np.ndarray
    _mask: np.ndarray = field(repr=False)  # the free mask padded with blocked pixels, uint8

    @cached_property
    def _padded(self):
        """The heights with a border of blocked (0) pixels: shape (rows + 2, cols + 2)."""
        return _kernels.chessboard_height(self._mask, numba.get_num_threads())

    @cached_property
    def height(self):
        return self._padded[1:-1, 1:-1]

    @cached_property
    def levels(self):
        return int(self.height.max())

    @property
    def shape(self):
        return self.free.shape

    @cached_property
    def degree(self):
        """ndarray of uint8, shape (rows, cols): free 8-neighbours of each free pixel."""
        return _kernels.degree(self._mask)

    def layer(self, tau):
        """Boolean mask of layer ``tau`` (pixels with ``height > tau``)."""
        return self.height > _validate.level(tau)

    def components(self, tau):
        """The 8-connected components of layer ``tau`` as :class:`Components`."""
        return threshold_components(self.height, tau)


def height_map(free):
    """Height of every pixel in the contraction pyramid.

    Parameters
    ----------
    free : array_like of bool, shape (rows, cols)
        True where walkable.

    Returns
    -------
    ndarray of int32, shape (rows, cols)
        The number of layers each pixel survives; 0 on blocked pixels.

    Notes
    -----
    Peeling border pixels layer by layer is an erosion by the 3x3 square, so
    the height is the chessboard distance to the nearest blocked pixel, with
    the outside of the image blocked.  It is computed by two raster passes of
    the unit 3x3 chamfer mask, which is exact for the chessboard metric
    (Rosenfeld and Pfaltz 1966), in O(rows * cols).  The rows are cut into
    one strip per thread; each strip is done on its own and the cut rows then
    pass their distances across the cuts, which gives the same heights.

    References
    ----------
    .. [1] A. Rosenfeld and J. L. Pfaltz, "Sequential operations in digital
       picture processing", J. ACM 13(4), 1966. :doi:`10.1145/321356.321357`

    Examples
    --------
    >>> import numpy as np
    >>> free = np.ones((3, 5), dtype=bool)
    >>> height_map(free)
    array([[1, 1, 1, 1, 1],
           [1, 2, 2, 2, 1],
           [1, 1, 1, 1, 1]], dtype=int32)
    """
    return contraction_pyramid(free).height


def degree_map(free):
    """Number of free 8-neighbours of every free pixel (0 on blocked pixels).

    Examples
    --------
    >>> import numpy as np
    >>> degree_map(np.ones((2, 3), dtype=bool))
    array([[3, 5, 3],
           [3, 5, 3]], dtype=uint8)
    """
    return _kernels.degree(_kernels.pad(_validate.free_mask(free)))


def contraction_pyramid(free):
    """Build the contraction pyramid of a free-space mask.

    Parameters
    ----------
    free : array_like of bool, shape (rows, cols)
        True where walkable; needs at least one free pixel.

    Returns
    -------
    Pyramid
        Its heights are computed on first use, by :func:`height_map`'s passes.

    Examples
    --------
    >>> import numpy as np
    >>> free = np.zeros((7, 9), dtype=bool)
    >>> free[1:6, 1:8] = True
    >>> p = contraction_pyramid(free)
    >>> p.levels, int(p.layer(2).sum())
    (3, 3)
    """
    free = _validate.free_mask(free)
    return Pyramid(free=free, _mask=_kernels.pad(free))


def threshold_components(height, tau):
    """Threshold-connected components: the 8-connected components of ``height > tau``.

    Parameters
    ----------
    height : ndarray of int, shape (rows, cols)
        A height map, e.g. ``Pyramid.height``.
    tau : int
        Layer index (>= 0).  ``tau = 0`` gives the connected parts of the free space.

    Returns
    -------
    Components

    Examples
    --------
    >>> import numpy as np
    >>> h = np.array([[1, 2, 1, 2, 1]])
    >>> threshold_components(h, 1).count
    2
    """
    from scipy import ndimage  # here: importing it costs a quarter second the rooms job does not need

    height = np.asarray(height)
    tau = _validate.level(tau)
    labels, count = ndimage.label(height > tau, structure=_EIGHT)
    return Components(labels=labels.astype(np.int32, copy=False), count=int(count), tau=tau)
