"""Connected components of a boolean mask, found from the runs of its rows.

A *run* is a stretch of pixels of one value along a row, as long as it goes.
The 8-connected components of the pixels of that value are made of runs: two
runs of consecutive rows are in the same component when they touch, side by
side or diagonally, that is when the columns of one, widened by a pixel on
each side, overlap those of the other.

So the components are found without visiting pixels one by one:

1. the runs of every row are listed (rows in parallel; a row is read eight
   pixels, one 8-byte word, at a time where it is uniform);
2. the runs of each pair of consecutive rows are walked side by side, and
   those that touch are joined in a union-find forest (each run points to a
   run of its component, the first one at the root);
3. the sizes of the runs are summed at the roots, and whether a run is on
   the image edge is noted there.

The cost is one read of the mask plus a few steps per run, whatever the
size of the components; there is no queue and no labelled image.  Used by
:mod:`.clean` (specks: the small components, painted run by run) and
:mod:`._openings` (walls: is this blocked pixel on a large component), and
by the rooms of a cut plan, whose specks are the plan's less those that a
virtual wall joins to a wall (:meth:`Components.touching`).
"""

from dataclasses import dataclass

import numba as nb
import numpy as np

__all__ = []

_jit = nb.njit(cache=True, nogil=True)
_pjit = nb.njit(cache=True, nogil=True, parallel=True)

_ONES = np.uint64(0x0101010101010101)  # eight True pixels, read as one word


def _words(f):
    """The pixels of the C-contiguous bool array ``f``, flat, as bytes and as 8-byte words (the tail is bytes only).

    Returns
    -------
    flat : ndarray of uint8, shape (f.size,)
    words : ndarray of uint64, shape (f.size // 8,)
        Views of the same memory: ``words[k]`` holds ``flat[8 k .. 8 k + 7]``.
    """
    flat = f.reshape(-1).view(np.uint8)
    return flat, flat[:flat.size // 8 * 8].view(np.uint64)


@_jit
def _skip(flat, words, p, end, value):
    """The first position in ``p .. end - 1`` whose pixel is not ``value`` (True or False); ``end`` if none."""
    full = _ONES if value else np.uint64(0)
    while p < end:
        if (p & 7) == 0 and p + 8 <= end and words[p >> 3] == full:
            p += 8
        elif (flat[p] != 0) != value:
            return p
        else:
            p += 1
    return end


@_pjit
def _count_runs(flat, words, rows, cols, value, first):
    """``first[y + 1]`` = the number of runs of ``value`` in row ``y`` of the (rows, cols) mask ``flat``."""
    for y in nb.prange(rows):
        p = y * cols
        end = p + cols
        n = 0
        while p < end:
            p = _skip(flat, words, p, end, not value)
            if p == end:
                break
            p = _skip(flat, words, p, end, value)
            n += 1
        first[y + 1] = n


@_pjit
def _fill_runs(flat, words, rows, cols, value, first, start, stop):
    """Write the runs of ``value`` of every row: run ``j`` of row ``y`` (``first[y] <= j < first[y + 1]``)
    is columns ``start[j] .. stop[j] - 1``."""
    for y in nb.prange(rows):
        p = y * cols
        end = p + cols
        j = first[y]
        while p < end:
            p = _skip(flat, words, p, end, not value)
            if p == end:
                break
            start[j] = p - y * cols
            p = _skip(flat, words, p, end, value)
            stop[j] = p - y * cols
            j += 1


def _runs(mask, value):
    """The runs of ``value`` in the rows of ``mask``.

    Parameters
    ----------
    mask : ndarray of bool, shape (rows, cols), C-contiguous
    value : bool

    Returns
    -------
    first : ndarray of int64, shape (rows + 1,)
        The runs of row ``y`` are ``first[y] .. first[y + 1] - 1``, in order.
    start, stop : ndarray of int64, shape (m,)
        Run ``j`` is columns ``start[j] .. stop[j] - 1`` of its row.
    """
    rows, cols = mask.shape
    flat, words = _words(mask)
    first = np.zeros(rows + 1, dtype=np.int64)
    _count_runs(flat, words, rows, cols, value, first)
    np.cumsum(first, out=first)
    start = np.empty(first[-1], dtype=np.int64)
    stop = np.empty(first[-1], dtype=np.int64)
    _fill_runs(flat, words, rows, cols, value, first, start, stop)
    return first, start, stop


@_jit
def _root(parent, j):
    """The root of run ``j`` in the union-find forest ``parent`` (which this halves on the way)."""
    while parent[j] != j:
        parent[j] = parent[parent[j]]
        j = parent[j]
    return j


@_jit
def _components(first, start, stop, rows, cols):
    """Join the runs (see :func:`_runs`) into 8-connected components.

    Returns
    -------
    root : ndarray of int64, shape (m,)
        The first run of each run's component.
    size : ndarray of int64, shape (m,)
        At each root, the pixels of its component.
    edge : ndarray of bool, shape (m,)
        At each root, whether its component touches the image edge.
    """
    m = start.shape[0]
    root = np.arange(m)
    for y in range(1, rows):
        i, i1 = first[y - 1], first[y]
        j, j1 = first[y], first[y + 1]
        while i < i1 and j < j1:
            if start[j] <= stop[i] and start[i] <= stop[j]:  # they touch, diagonally at least
                a, b = _root(root, i), _root(root, j)
                if a != b:
                    root[max(a, b)] = min(a, b)
            if stop[i] < stop[j]:
                i += 1
            else:
                j += 1
    size = np.zeros(m, dtype=np.int64)
    edge = np.zeros(m, dtype=np.bool_)
    for y in range(rows):
        for j in range(first[y], first[y + 1]):
            r = j if root[j] == j else _root(root, root[j])
            root[j] = r  # roots come first, so each run now points to its root
            size[r] += stop[j] - start[j]
            if y == 0 or y == rows - 1 or start[j] == 0 or stop[j] == cols:
                edge[r] = True
    return root, size, edge


@_jit
def _small_roots(size, edge, limit, keep_edge, exclude):
    """Per run, at the roots: whether its component is small (see :meth:`Components.small`)."""
    return (size <= limit) & ~(edge & keep_edge) & ~exclude


@_pjit
def _paint(first, start, stop, root, small, out):
    """Set ``out`` (rows, cols) True on the runs whose root is ``small``."""
    for y in nb.prange(out.shape[0]):
        for j in range(first[y], first[y + 1]):
            if small[root[j]]:
                out[y, start[j]:stop[j]] = True


@_jit
def _run_at(first, start, stop, y, x):
    """The run of row ``y`` holding column ``x``, or -1."""
    lo, hi = first[y], first[y + 1]  # the last run of the row starting at or before x
    if lo == hi or start[lo] > x:
        return -1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if start[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo if x < stop[lo] else -1


@_jit
def _large_at(first, start, stop, root, small, ys, xs):
    """Whether the component of each pixel ``(ys[k], xs[k])`` (of the runs' value) is not small."""
    out = np.empty(ys.shape[0], dtype=np.bool_)
    for k in range(ys.shape[0]):
        j = _run_at(first, start, stop, ys[k], xs[k])
        out[k] = not small[root[j]]
    return out


@_jit
def _touching(first, start, stop, root, rows, cols, ys, xs):
    """Per run, at the roots: whether its component has a pixel 8-adjacent to one of ``(ys, xs)``."""
    out = np.zeros(start.shape[0], dtype=np.bool_)
    for k in range(ys.shape[0]):
        for y in range(max(ys[k] - 1, 0), min(ys[k] + 2, rows)):
            for x in range(max(xs[k] - 1, 0), min(xs[k] + 2, cols)):
                j = _run_at(first, start, stop, y, x)
                if j >= 0:
                    out[root[j]] = True
    return out


@dataclass(frozen=True, eq=False)
class Components:
    """The 8-connected components of the pixels of one value of a mask, as runs.

    Attributes
    ----------
    shape : tuple of int
        ``(rows, cols)`` of the mask.
    first, start, stop : ndarray of int64
        The runs, see :func:`_runs`.
    root, size, edge : ndarray
        Their components, see :func:`_components`.
    """

    shape: tuple
    first: np.ndarray
    start: np.ndarray
    stop: np.ndarray
    root: np.ndarray
    size: np.ndarray
    edge: np.ndarray

    def _small(self, limit, keep_edge, exclude):
        if exclude is None:
            exclude = np.zeros(self.size.shape, dtype=bool)
        return _small_roots(self.size, self.edge, np.int64(limit), bool(keep_edge), exclude)

    def small(self, limit, *, keep_edge, exclude=None):
        """ndarray of bool, shape (rows, cols): True on the components of at most ``limit`` pixels.

        With ``keep_edge`` a component that touches the image edge is never
        small; ``exclude`` (per run, read at the roots, e.g. from
        :meth:`touching`) marks components that are not small either.
        """
        out = np.zeros(self.shape, dtype=bool)  # numpy's zeroed pages cost nothing until painted
        _paint(self.first, self.start, self.stop, self.root, self._small(limit, keep_edge, exclude), out)
        return out

    def any_small(self, limit, *, keep_edge, exclude=None):
        """Whether :meth:`small` would mark any pixel (read at the roots, without painting the raster)."""
        return bool(self._small(limit, keep_edge, exclude)[self.root].any())

    def large_at(self, ys, xs, limit, *, keep_edge):
        """ndarray of bool, shape (k,): whether each pixel ``(ys[k], xs[k])`` of the value is on a component
        that is not small (pixels of the other value give unspecified answers)."""
        return _large_at(self.first, self.start, self.stop, self.root, self._small(limit, keep_edge, None),
                         np.asarray(ys, dtype=np.int64), np.asarray(xs, dtype=np.int64))

    def touching(self, ys, xs):
        """ndarray of bool, shape (m,): per run, at the roots, whether the component has a pixel
        8-adjacent to (or at) one of the pixels ``(ys, xs)``."""
        return _touching(self.first, self.start, self.stop, self.root, *self.shape,
                         np.asarray(ys, dtype=np.int64), np.asarray(xs, dtype=np.int64))


def components(mask, value):
    """The 8-connected components of ``mask == value``: :class:`Components`.

    Examples
    --------
    >>> import numpy as np
    >>> mask = np.zeros((4, 6), dtype=bool)
    >>> mask[1, 1] = mask[2, 2] = mask[1, 4] = True
    >>> c = components(mask, True)
    >>> int(c.small(1, keep_edge=True).sum()), int(c.small(2, keep_edge=True).sum())
    (1, 3)
    """
    mask = np.ascontiguousarray(mask, dtype=bool)
    first, start, stop = _runs(mask, bool(value))
    return Components(mask.shape, first, start, stop, *_components(first, start, stop, *mask.shape))


def small_components(mask, limit, *, value, keep_edge):
    """The pixels of the 8-connected components of ``mask == value`` of at most ``limit`` pixels.

    Parameters
    ----------
    mask : array_like of bool, shape (rows, cols)
    limit : int
        Largest small component, in pixels (0: none is small).
    value : bool
        Components of the True pixels, or of the False ones.
    keep_edge : bool
        Components that touch the image edge are never small.

    Returns
    -------
    ndarray of bool, shape (rows, cols)
        True on the small components.
    """
    return components(mask, value).small(limit, keep_edge=keep_edge)
