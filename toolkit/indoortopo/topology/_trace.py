"""Compiled boundary tracer behind :func:`indoortopo.topology.vector._polygons`.

The outlines of the regions of a label raster are traced along pixel edges,
on the corner grid: vertex ``(r, c)`` is the top-left corner of pixel
``(r, c)``, so a ``H x W`` raster has ``(H + 1) x (W + 1)`` vertices.  Rows
grow downwards; directions 0..3 are E, S, W, N (clockwise on screen, so a
right turn is ``d + 1`` and a left turn ``d + 3`` modulo 4).

Components
    A *component* is a 4-connected set of pixels of one label.  It is found
    on row runs (maximal horizontal stretches of one label): runs of
    successive rows that overlap in at least one column and carry the same
    label are merged by union-find.  The union keeps the smallest run index
    as root, so numbering the roots in run order gives components in raster
    order of their first pixel.

Tracing
    Every boundary cycle is walked with its component ``C`` on the left.
    Arriving at a vertex in direction ``d``, let AL and AR be the pixels
    ahead-left and ahead-right.  If AR is in ``C`` the walk turns right
    (concave corner), else if AL is in ``C`` it goes straight, else it turns
    left (convex corner).  Only the vertices where the direction changes are
    kept, so collinear edge vertices never appear in a ring.

Pinch vertices
    At a vertex where two diagonal pixels have one label and the two other
    pixels do not, AR has the label but AL does not.  The label test alone
    cannot tell whether AR is in ``C`` (4-connectivity does not connect the
    two pixels through the corner, but they may be connected elsewhere), so
    the run of AR is looked up and its component compared with ``C``:

    * different components: the walk turns left and stays around its own
      pixel, so each component gets its own ring and the two polygons touch
      at the vertex (a valid MultiPolygon);
    * same component: the walk turns right, through the corner, which
      splits what would be a self-touching ring into two simple rings, a
      shell and a hole (or two holes) touching at the vertex, as OGC
      validity requires.

    Either way every ring passes each vertex at most once.

Shells and holes
    A cycle with its component on the left has a negative shoelace area in
    (x = column, y = row) when it is the component's outer boundary and a
    positive one when it bounds a hole; a component has exactly one outer
    cycle.  Since each cycle records its component, holes are assigned
    without any point-in-polygon test.

Scanning
    Each cycle contains a westward edge on the top side of one of its
    component's pixels (a rectilinear closed curve runs in all four
    directions).  Rows are scanned run by run for pixels whose upper
    neighbour has another label and whose top edge has not been walked yet
    (``visited``, set whenever a walk goes west); each such pixel starts a
    new cycle.  The total work is one pass over the raster plus the length
    of all boundaries.
"""

import numba as nb
import numpy as np

__all__ = []

_jit = nb.njit(cache=True, nogil=True)

# pixels around vertex (r, c) as offsets: NE, SE, SW, NW; ahead-left of
# direction d is _PR/_PC[d], ahead-right is [d + 1]
_PR = np.array([-1, 0, 0, -1], dtype=np.int64)
_PC = np.array([0, 0, -1, -1], dtype=np.int64)
# steps E, S, W, N
_DR = np.array([0, 1, 0, -1], dtype=np.int64)
_DC = np.array([1, 0, -1, 0], dtype=np.int64)


@_jit
def _resized(a, n, size):
    """A new array of ``size`` elements holding ``a[:n]`` (one specialisation per dtype for growing and trimming).

    numba compiles a jitted callee for the argument types it first sees,
    and a counter that starts as the literal ``0`` is first seen as
    ``Literal[int](0)``: that compiles a specialisation nobody calls, so the
    counters passed here start as ``np.int64(0)``.
    """
    b = np.empty(size, dtype=a.dtype)
    for i in range(n):  # a loop, not b[:n] = a[:n]: that compiles numba's shape-mismatch message
        b[i] = a[i]
    return b


@_jit
def row_runs(lab, count):
    """Runs of labels 1..count in raster order.

    Returns
    -------
    start, stop : int32 (n,)
        First and one-past-last column of each run.
    value : int32 (n,)
        Label of each run.
    row : int64 (H + 1,)
        Runs of row ``r`` are ``row[r]:row[r + 1]``.
    """
    h, w = lab.shape
    cap = 4 * h + 16
    start = np.empty(cap, dtype=np.int32)
    stop = np.empty(cap, dtype=np.int32)
    value = np.empty(cap, dtype=np.int32)
    row = np.empty(h + 1, dtype=np.int64)
    n = np.int64(0)  # not the literal 0: see _resized
    for r in range(h):
        row[r] = n
        c = 0
        while c < w:
            v = lab[r, c]
            s = c
            c += 1
            while c < w and lab[r, c] == v:
                c += 1
            if 0 < v <= count:
                if n == start.shape[0]:
                    start = _resized(start, n, 2 * n)
                    stop = _resized(stop, n, 2 * n)
                    value = _resized(value, n, 2 * n)
                start[n] = s
                stop[n] = c
                value[n] = v
                n += 1
    row[h] = n
    return start[:n], stop[:n], value[:n], row


@_jit
def _find(parent, i):
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:
        nxt = parent[i]
        parent[i] = root
        i = nxt
    return root


@_jit
def run_components(start, stop, value, row):
    """4-connected components of the runs.

    Returns
    -------
    comp : int32 (n,)
        Component of each run, numbered in raster order of first pixels.
    comp_label : int32 (n_comp,)
        Label of each component.
    """
    n = start.shape[0]
    h = row.shape[0] - 1
    parent = np.empty(n, dtype=np.int64)
    for k in range(n):
        parent[k] = k
    for r in range(1, h):
        i, i_end = row[r - 1], row[r]
        j, j_end = row[r], row[r + 1]
        while i < i_end and j < j_end:
            if value[i] == value[j] and start[i] < stop[j] and start[j] < stop[i]:
                a = _find(parent, i)
                b = _find(parent, j)
                if a < b:
                    parent[b] = a
                elif b < a:
                    parent[a] = b
            if stop[i] < stop[j]:
                i += 1
            elif stop[j] < stop[i]:
                j += 1
            else:
                i += 1
                j += 1
    comp = np.empty(n, dtype=np.int32)
    comp_label = np.empty(n, dtype=np.int32)
    m = np.int64(0)  # not the literal 0: see _resized
    for k in range(n):
        root = _find(parent, k)
        if root == k:  # roots are the smallest index of their set
            comp[k] = m
            comp_label[m] = value[k]
            m += 1
        else:
            comp[k] = comp[root]
    return comp, _resized(comp_label, m, m)


@_jit
def _run_at(start, row, r, c):
    """Index of the run covering pixel (r, c) (which must be in a run)."""
    lo = row[r]
    hi = row[r + 1] - 1
    while lo < hi:
        mid = (lo + hi + 1) >> 1
        if start[mid] <= c:
            lo = mid
        else:
            hi = mid - 1
    return lo


@_jit
def _at(lab, r, c, h, w):
    if r < 0 or c < 0 or r >= h or c >= w:
        return 0
    return lab[r, c]


@_jit
def trace_rings(lab, count, flip):
    """Corner vertices of every boundary cycle of the labels 1..count.

    Parameters
    ----------
    lab : int32 (H, W)
        Label raster; labels outside 1..count are background.
    count : int
        Largest label traced.
    flip : bool
        Reverse every ring (for transforms with a positive determinant, so
        that shells come out counter-clockwise in map coordinates).

    Returns
    -------
    rows, cols : int32 (n_vertices,)
        Ring vertices (pixel corners); each ring is closed (its first vertex
        is repeated at its end).
    ring_ptr : int64 (n_rings + 1,)
        Ring ``k`` is ``ring_ptr[k]:ring_ptr[k + 1]`` of the vertices.
    ring_comp : int32 (n_rings,)
        Component on the inside (left, before ``flip``) of each ring.
    ring_hole : bool (n_rings,)
        True for holes, False for the one shell of each component.
    comp_label : int32 (n_comp,)
        Label of each component.
    """
    h, w = lab.shape
    start, stop, value, row = row_runs(lab, count)
    comp, comp_label = run_components(start, stop, value, row)
    visited = np.zeros((h, w), dtype=np.bool_)
    vrow = np.empty(1 << 16, dtype=np.int32)
    vcol = np.empty(1 << 16, dtype=np.int32)
    ring = np.empty(3 << 10, dtype=np.int64)  # per ring: end of its vertices, component, hole (0/1)
    nv = np.int64(0)  # not the literal 0: see _resized
    nr = 0
    ncols = 0
    cols = np.empty(w, dtype=np.int64)
    for r in range(h):
        i = row[r - 1] if r > 0 else 0  # runs of the row above not left of the current run
        i_end = row[r]
        for k in range(row[r], row[r + 1]):
            v = value[k]
            cmp = comp[k]
            s = start[k]
            e = stop[k]
            while i < i_end and stop[i] <= s:
                i += 1
            # columns of the run whose upper neighbour has another label
            ncols = 0
            c0 = s
            ii = i
            while ii < i_end and start[ii] < e:
                if value[ii] == v:
                    for c in range(c0, max(start[ii], s)):
                        cols[ncols] = c
                        ncols += 1
                    c0 = stop[ii]
                ii += 1
            for c in range(c0, e):
                cols[ncols] = c
                ncols += 1
            for ic in range(ncols):
                c = cols[ic]
                if visited[r, c]:
                    continue
                # walk the cycle through the top edge of (r, c), westwards
                visited[r, c] = True
                first = nv
                y = r
                x = c
                d = 2
                while True:
                    d1 = (d + 1) & 3
                    al = _at(lab, y + _PR[d], x + _PC[d], h, w)
                    ar = _at(lab, y + _PR[d1], x + _PC[d1], h, w)
                    if ar == v:
                        if al == v:
                            nd = d1
                        else:  # pinch vertex
                            rr = y + _PR[d1]
                            cc = x + _PC[d1]
                            nd = d1 if comp[_run_at(start, row, rr, cc)] == cmp else (d + 3) & 3
                    elif al == v:
                        nd = d
                    else:
                        nd = (d + 3) & 3
                    if nd != d:
                        if nv + 1 >= vrow.shape[0]:
                            vrow = _resized(vrow, nv, 2 * vrow.shape[0])
                            vcol = _resized(vcol, nv, 2 * vcol.shape[0])
                        vrow[nv] = y
                        vcol[nv] = x
                        nv += 1
                        d = nd
                    if d == 2:
                        visited[y, x - 1] = True
                    y += _DR[d]
                    x += _DC[d]
                    if d == 2 and y == r and x == c:
                        break
                # close the ring, measure it, orient it
                vrow[nv] = vrow[first]
                vcol[nv] = vcol[first]
                nv += 1
                area2 = 0
                for q in range(first, nv - 1):
                    area2 += np.int64(vcol[q]) * vrow[q + 1] - np.int64(vcol[q + 1]) * vrow[q]
                if flip:
                    p = first
                    q = nv - 1
                    while p < q:
                        vrow[p], vrow[q] = vrow[q], vrow[p]
                        vcol[p], vcol[q] = vcol[q], vcol[p]
                        p += 1
                        q -= 1
                if 3 * nr + 3 > ring.shape[0]:
                    ring = _resized(ring, 3 * nr, 2 * ring.shape[0])
                ring[3 * nr] = nv
                ring[3 * nr + 1] = cmp
                ring[3 * nr + 2] = area2 > 0
                nr += 1
    ring_ptr = np.empty(nr + 1, dtype=np.int64)
    ring_comp = np.empty(nr, dtype=np.int32)
    ring_hole = np.empty(nr, dtype=np.bool_)
    ring_ptr[0] = 0
    for k in range(nr):
        ring_ptr[k + 1] = ring[3 * k]
        ring_comp[k] = ring[3 * k + 1]
        ring_hole[k] = ring[3 * k + 2] != 0
    return _resized(vrow, nv, nv), _resized(vcol, nv, nv), ring_ptr, ring_comp, ring_hole, comp_label
