"""Compiled per-pixel passes behind :mod:`indoortopo.topology.pyramid` and :mod:`indoortopo.topology.tree`.

The kernels work on *padded* C-contiguous arrays: a plan of shape
``(rows, cols)`` is stored as ``(rows + 2, cols + 2)`` with a ring of blocked
pixels (0) around it, which is exactly the brief's rule that the image edge
counts as blocked, and which lets every neighbour access go without a bounds
check.  Flat indices below are indices into the padded array.  Neighbour
codes 0..7 are N, NE, E, SE, S, SW, W, NW; code 8 marks a pixel without a
strictly higher neighbour, 9 a blocked pixel and 10 a kernel pixel once its
kernel is labelled.

Everything is compiled once by numba and cached on disk, so later processes
start warm.
"""

import numba as nb
import numpy as np

from . import _bands
try:  # an LLVM cttz intrinsic; numba keeps it outside its public API, so fall back to a loop
    from numba.cpython.unsafe.numbers import trailing_zeros
except ImportError:  # pragma: no cover - numba versions without it
    @nb.njit(cache=True, nogil=True)
    def trailing_zeros(w):
        n = 0
        while n < 64 and not (w >> np.uint64(n)) & np.uint64(1):
            n += 1
        return n

__all__ = []

_jit = nb.njit(cache=True, nogil=True)
_pjit = nb.njit(cache=True, nogil=True, parallel=True)

FLAT = 8
BLOCKED = 9
KERNEL = 10


@_jit
def _offsets(width):
    return np.array(
        [-width, -width + 1, 1, width + 1, width, width - 1, -1, -width - 1], dtype=np.int64
    )


def pad(free):
    """Copy a (rows, cols) mask into a zero-padded uint8 array."""
    out = np.zeros((free.shape[0] + 2, free.shape[1] + 2), dtype=np.uint8)
    out[1:-1, 1:-1] = free
    return out


_FAR = 1 << 30  # "no blocked pixel seen yet" at a strip's cut


@_jit
def _correct_across(h, src, stop, step):
    """Lower rows ``src + step, src + 2 step, ...`` by distances through row ``src``.

    ``h[src]`` holds distances to the blocked pixels on its side of a cut.
    The distance of a pixel on the other side to those pixels is the best
    over the pixels x of row ``src`` of ``L_inf(p, x) + h[x]`` (a shortest
    8-path crosses the row), which a chamfer pass away from the row
    computes.  It stops at the first row that it does not lower: chessboard
    distances are 1-Lipschitz, so no later row would be lowered either.
    """
    cols = h.shape[1]
    prev = h[src].copy()
    cur = np.empty(cols, dtype=np.int32)
    r = src + step
    while r != stop:
        cur[0] = 0
        cur[cols - 1] = 0
        for c in range(1, cols - 1):
            cur[c] = min(prev[c - 1], prev[c], prev[c + 1]) + 1
        for c in range(1, cols - 1):
            cur[c] = min(cur[c], cur[c - 1] + 1)
        for c in range(cols - 2, 0, -1):
            cur[c] = min(cur[c], cur[c + 1] + 1)
        lowered = False
        for c in range(1, cols - 1):
            if cur[c] < h[r, c]:
                h[r, c] = cur[c]
                lowered = True
        if not lowered:
            return
        prev, cur = cur, prev
        r += step


def chessboard_height(fp, nstrips):
    """Chessboard distance to the nearest blocked pixel, on a padded mask (int32).

    See :func:`_chessboard_height`; the result is allocated by numpy (see
    :func:`kernel_basins`).
    """
    return _chessboard_height(fp, nstrips, np.zeros(fp.shape, dtype=np.int32))


@_pjit
def _chessboard_height(fp, nstrips, h):
    """Chessboard distance to the nearest blocked pixel, on a padded mask, into zeroed ``h``.

    Two raster passes of the 3x3 chamfer mask with unit weights, which is
    exact for the chessboard metric.  Each row is done as a vectorisable
    pass over the previous row followed by a running minimum along the row.
    The rows are cut into ``nstrips`` strips done in parallel, each as if
    nothing beyond its cuts were blocked; then every cut row passes its
    distances across the cut (:func:`_correct_across`), upwards strip by
    strip from the bottom and then downwards, which makes the result exact.
    Those passes stop after about the height of the plan's widest space
    across the cut, so they add little.
    """
    rows, cols = fp.shape
    n = rows - 2
    s = max(1, min(nstrips, n // 64))
    for i in nb.prange(s):
        _chamfer_strip(fp, h, 1 + (n * i) // s, 1 + (n * (i + 1)) // s)
    top, up, down = np.int64(0), np.int64(-1), np.int64(1)  # variables: literals compile a callee each
    for i in range(s - 1, 0, -1):
        _correct_across(h, 1 + (n * i) // s, top, up)
    for i in range(1, s):
        _correct_across(h, (n * i) // s, rows - 1, down)
    return h


@_jit
def _chamfer_strip(fp, h, r0, r1):
    """The two chamfer passes of :func:`_chessboard_height` over rows ``r0 .. r1 - 1``, as if nothing beyond were blocked.

    Compiled apart from the parallel loop, whose body numba compiles twice.
    """
    rows, cols = fp.shape
    for r in range(r0, r1):
        if r == r0 and r0 > 1:
            for c in range(1, cols - 1):
                h[r, c] = _FAR * np.int32(fp[r, c])
        else:
            for c in range(1, cols - 1):
                v = min(h[r - 1, c - 1], h[r - 1, c], h[r - 1, c + 1]) + 1
                h[r, c] = v * np.int32(fp[r, c])
        for c in range(1, cols - 1):
            h[r, c] = min(h[r, c], h[r, c - 1] + 1)
    for r in range(r1 - 1, r0 - 1, -1):
        if r < r1 - 1 or r1 == rows - 1:
            for c in range(1, cols - 1):
                h[r, c] = min(h[r, c], min(h[r + 1, c - 1], h[r + 1, c], h[r + 1, c + 1]) + 1)
        for c in range(cols - 2, 0, -1):
            h[r, c] = min(h[r, c], h[r, c + 1] + 1)


@_pjit
def degree(fp):
    """Number of free 8-neighbours of each pixel of a padded mask (0 when blocked)."""
    rows, cols = fp.shape
    deg = np.zeros((rows - 2, cols - 2), dtype=np.uint8)
    for r in nb.prange(1, rows - 1):
        for c in range(1, cols - 1):
            if fp[r, c]:
                deg[r - 1, c - 1] = (
                    fp[r - 1, c - 1] + fp[r - 1, c] + fp[r - 1, c + 1] + fp[r, c - 1]
                    + fp[r, c + 1] + fp[r + 1, c - 1] + fp[r + 1, c] + fp[r + 1, c + 1]
                )
    return deg


@_jit
def _code_row(up, mid, down, out):
    """Ascent codes of the inner pixels of one row; returns how many are flat.

    ``up``, ``mid`` and ``down`` are the height rows above, at and below the
    row, ``out`` its code row.  Chessboard heights of neighbours differ by at
    most one, so the highest strictly higher neighbour is the first one in
    code order that is higher at all: the selects below go from the last
    code to the first.  Contiguous views indexed from 0 make the loop free
    of branches and index checks, which the compiler vectorises.
    """
    n = mid.shape[0] - 2
    uw = up[0:n]
    un = up[1:n + 1]
    ue = up[2:n + 2]
    mw = mid[0:n]
    mc = mid[1:n + 1]
    me = mid[2:n + 2]
    dw = down[0:n]
    dn = down[1:n + 1]
    de = down[2:n + 2]
    o = out[1:n + 1]
    cnt = 0
    for j in range(n):
        v = mc[j]
        k = np.uint8(FLAT)
        k = np.uint8(7) if uw[j] > v else k
        k = np.uint8(6) if mw[j] > v else k
        k = np.uint8(5) if dw[j] > v else k
        k = np.uint8(4) if dn[j] > v else k
        k = np.uint8(3) if de[j] > v else k
        k = np.uint8(2) if me[j] > v else k
        k = np.uint8(1) if ue[j] > v else k
        k = np.uint8(0) if un[j] > v else k
        k = np.uint8(BLOCKED) if v == 0 else k
        o[j] = k
        cnt += k == FLAT
    return cnt


@_jit
def _count_flat(codes):
    n = 0
    for j in range(codes.shape[0]):
        n += codes[j] == FLAT
    return n


_SCAN = 32  # columns per block when the flat pixels of a row are collected


@_jit
def _ascent(hp, code, labels, nflat, r0, r1):
    """Fill the ascent direction codes of rows ``r0:r1``; their numbers of flat pixels into ``nflat``.

    ``code`` (uint8) and ``labels`` (int32, zeroed) are flat arrays of
    ``hp.size`` entries; the columns of a row's flat pixels are kept at the
    start of its label row, for :func:`_flat_pixels`, which lists them and
    zeroes them again.  The code of a free pixel is the
    direction of its highest strictly higher neighbour (the first on ties);
    pixels without one (``FLAT``) are listed in scan order.  A row is coded
    by :func:`_code_row`; its flat pixels are then picked from the blocks of
    ``_SCAN`` codes that hold any, and their columns kept at the start of
    the label row until all rows are counted.
    """
    rows, cols = hp.shape
    code2 = code.reshape(rows, cols)
    labels2 = labels.reshape(rows, cols)
    for r in range(r0, r1):  # bands of rows in threads (see _bands)
        nflat[r] = _ascent_row(hp, code2[r], labels2[r], r)


@_jit
def _flat_pixels(labels, cols, nflat, start, flat, r0, r1):
    """The flat pixels of rows ``r0:r1`` (see :func:`_ascent`) into ``flat`` from ``start[r]``, in scan order."""
    for r in range(r0, r1):
        base = r * cols
        j = start[r]
        for t in range(nflat[r]):
            flat[j + t] = base + labels[base + t]
            labels[base + t] = 0


@_jit
def _ascent_row(hp, crow, lrow, r):
    """Row ``r`` of :func:`_ascent`: its codes into ``crow``, the columns of its flat pixels into ``lrow``; how many.

    Compiled apart from the parallel loop, whose body numba compiles twice.
    """
    rows, cols = hp.shape
    if r == 0 or r == rows - 1:
        crow[:] = BLOCKED
        return 0
    crow[0] = BLOCKED
    crow[cols - 1] = BLOCKED
    m = 0
    if _code_row(hp[r - 1], hp[r], hp[r + 1], crow):
        for b0 in range(1, cols - 1, _SCAN):
            b1 = min(b0 + _SCAN, cols - 1)
            if _count_flat(crow[b0:b1]):
                for c in range(b0, b1):
                    if crow[c] == FLAT:
                        lrow[m] = c
                        m += 1
    return m


def kernel_basins(hp):
    """Partition the free pixels into the basins of the kernels (regional maxima).

    Every free pixel follows its steepest ascent to exactly one kernel;
    plateaus are resolved by a breadth-first search from their exits, so a
    flat corridor between two exits splits at its geodesic middle.

    Returns
    -------
    labels : (rows+2, cols+2) int32, padded; 0 on blocked pixels, kernel 1..K
    kernel_height : (K,) int32
    kernel_size : (K,) int64, pixels of the kernel itself
    kernel_rep : (K, 2) int64, padded (row, col) of the kernel pixel nearest its centroid
    """
    rows, cols = hp.shape
    # allocated by numpy rather than inside the compiled code: numpy asks the
    # kernel for huge pages for large arrays, which makes touching them for
    # the first time several times cheaper than with 4 KiB pages; np.zeros
    # takes fresh pages from calloc, which come zeroed at no extra cost
    code = np.empty(rows * cols, dtype=np.uint8)
    labels = np.zeros(rows * cols, dtype=np.int32)
    nflat = np.zeros(rows, dtype=np.int64)
    _bands.run(_ascent, rows, hp, code, labels, nflat)
    start = np.zeros(rows + 1, dtype=np.int64)
    np.cumsum(nflat, out=start[1:])
    flat = np.empty(start[rows], dtype=np.int64)
    _bands.run(_flat_pixels, rows, labels, cols, nflat, start, flat)
    kh, ks, kr = _label_kernels(hp, code, labels, flat)
    nstrips = nb.get_num_threads()
    _bands.run(_follow_chains, max(1, min(nstrips, rows - 2)), code, labels, cols, nstrips)
    return labels.reshape(rows, cols), kh, ks, kr


@_pjit
def _plateau_exits(hf, code, flat, off):
    """For each flat pixel, the direction of a neighbour of equal height that has an ascent (255: none)."""
    nflat = flat.shape[0]
    seed = np.full(nflat, 255, dtype=np.uint8)
    for j in nb.prange(nflat):
        i = np.uint64(flat[j])
        v = hf[i]
        for k in range(8):
            q = i + off[k]
            if code[q] < FLAT and hf[q] == v:
                seed[j] = k
                break
    return seed


@_jit
def _label_kernels(hp, code, labels, flat):
    """Resolve plateaus with exits (BFS from the exits) and label the rest as kernels.

    Two adjacent pixels without a strictly higher neighbour have the same
    height, so the searches below need not compare heights.  Kernel pixels
    get the code ``KERNEL``.  Indices are unsigned (see
    :func:`_follow_chains`).
    """
    rows, cols = hp.shape
    hf = hp.ravel()
    off = _offsets(cols).astype(np.uint64)
    nflat = flat.shape[0]
    queue = np.empty(nflat, dtype=np.uint64)
    seed = _plateau_exits(hf, code, flat, off)
    head = 0
    tail = 0
    for j in range(nflat):
        if seed[j] != 255:
            code[flat[j]] = seed[j]
            queue[tail] = flat[j]
            tail += 1
    while head < tail:
        i = queue[head]
        head += 1
        for k in range(8):
            q = i + off[k]
            if code[q] == FLAT:
                code[q] = (k + 4) % 8  # points back at i
                queue[tail] = q
                tail += 1
    nk = 0
    kstart = np.empty(nflat + 1, dtype=np.int64)
    tail = 0
    for j in range(nflat):
        i0 = np.uint64(flat[j])
        if code[i0] != FLAT:
            continue
        nk += 1
        kstart[nk - 1] = tail
        code[i0] = KERNEL
        queue[tail] = i0
        tail += 1
        head = tail - 1
        while head < tail:
            i = queue[head]
            head += 1
            labels[i] = nk
            for k in range(8):
                q = i + off[k]
                if code[q] == FLAT:
                    code[q] = KERNEL
                    queue[tail] = q
                    tail += 1
    kstart[nk] = tail
    kernel_height = np.empty(nk, dtype=np.int32)
    kernel_size = np.empty(nk, dtype=np.int64)
    kernel_rep = np.empty((nk, 2), dtype=np.int64)
    # (row, col) of the kernel pixels in search order, one division each
    pr = np.empty(tail, dtype=np.int64)
    pc = np.empty(tail, dtype=np.int64)
    ucols = np.uint64(cols)
    for t in range(tail):
        r = queue[t] // ucols
        pr[t] = r
        pc[t] = queue[t] - r * ucols
    for a in range(nk):
        s = kstart[a]
        e = kstart[a + 1]
        sr = 0.0
        sc = 0.0
        for t in range(s, e):
            sr += pr[t]
            sc += pc[t]
        mr = sr / (e - s)
        mc = sc / (e - s)
        best = 1e300
        arg = s
        for t in range(s, e):
            d = (pr[t] - mr) ** 2 + (pc[t] - mc) ** 2
            if d < best:
                best = d
                arg = t
        kernel_rep[a, 0] = pr[arg]
        kernel_rep[a, 1] = pc[arg]
        kernel_height[a] = hf[queue[s]]
        kernel_size[a] = e - s
    return kernel_height, kernel_size, kernel_rep


_CHAIN = 4096  # ascent steps remembered per chain; longer chains are walked twice


@_jit
def _follow_chains(code, labels, cols, nstrips, t0, t1):
    """Give every unlabelled free pixel the label at the end of its ascent chain.

    The inner rows are cut into ``nstrips`` strips, ``t0:t1`` of them done here (bands of strips run
    in threads, see :mod:`indoortopo.topology._bands`).  A
    forward pass over a strip gives each pixel the label of its ascent
    neighbour where that is already known (which settles most pixels whose
    chain goes up or left); a backward pass then walks the chain of every
    pixel still unlabelled.  The walk remembers the pixels it passes (up to
    ``_CHAIN`` of them; a longer chain is walked a second time to write its
    label), and later walks stop at the first labelled pixel.  Two threads
    may walk into the same chain, but they then write the same label, so the
    result is the same.  Indices are unsigned (the offsets wrap around
    modulo 2**64), which spares the compiled code its checks for negative
    indices.
    """
    off = _offsets(cols).astype(np.uint64)
    rows = labels.shape[0] // cols
    n = rows - 2
    s = max(1, min(nstrips, n))
    for t in range(t0, t1):
        a = np.uint64((1 + (n * t) // s) * cols)
        b = np.uint64((1 + (n * (t + 1)) // s) * cols)
        stack = np.empty(_CHAIN, dtype=np.uint64)
        for i0 in range(a, b):
            k = code[i0]
            if k >= FLAT or labels[i0] != 0:
                continue
            lab = labels[i0 + off[k]]
            if lab != 0:
                labels[i0] = lab
        for j0 in range(b - a):
            i0 = b - np.uint64(1) - j0
            k = code[i0]
            # blocked and kernel pixels (codes above FLAT) need nothing
            if k >= FLAT or labels[i0] != 0:
                continue
            i = i0 + off[k]
            lab = labels[i]
            if lab != 0:
                labels[i0] = lab
                continue
            stack[0] = i0
            m = 1
            while lab == 0:
                if m < _CHAIN:
                    stack[m] = i
                m += 1
                i = i + off[code[i]]
                lab = labels[i]
            if m <= _CHAIN:
                for j in range(m):
                    labels[stack[j]] = lab
            else:
                i = i0
                while labels[i] == 0:
                    labels[i] = lab
                    i = i + off[code[i]]


@_pjit
def basin_boundaries(lp, hp, counts):
    """Adjacent pixel pairs (8-neighbourhood) of a padded label array whose labels differ.

    ``counts[r]`` is the number of such pairs whose first pixel is in row r
    (from :func:`_basin_tables`).  The pairs come in scan order of their
    first pixel, then E, SW, S, SE.

    Returns
    -------
    a, b : (m,) int32, the two labels, a < b
    level : (m,) int32, min(h_p, h_q): the pair stays connected up to this height
    p, q : (m,) int64, padded flat indices of the pixels in a and in b
    """
    rows, cols = lp.shape
    lf = lp.ravel()
    hf = hp.ravel()
    fwd = np.array([1, cols - 1, cols, cols + 1], dtype=np.int64)  # E, SW, S, SE
    offs = np.zeros(rows + 1, dtype=np.int64)
    for r in range(rows):
        offs[r + 1] = offs[r] + counts[r]
    total = offs[rows]
    a = np.empty(total, dtype=np.int32)
    b = np.empty(total, dtype=np.int32)
    level = np.empty(total, dtype=np.int32)
    p = np.empty(total, dtype=np.int64)
    q = np.empty(total, dtype=np.int64)
    for r in nb.prange(1, rows - 1):
        if counts[r] == 0:
            continue
        m = offs[r]
        for c in range(1, cols - 1):
            i = r * cols + c
            la = lf[i]
            if la == 0:
                continue
            for k in range(4):
                j = i + fwd[k]
                lb = lf[j]
                if lb != la and lb != 0:
                    if la < lb:
                        a[m] = la
                        b[m] = lb
                        p[m] = i
                        q[m] = j
                    else:
                        a[m] = lb
                        b[m] = la
                        p[m] = j
                        q[m] = i
                    level[m] = min(hf[i], hf[j])
                    m += 1
    return a, b, level, p, q


def basin_tables(lp, hp, offset, nthreads, cap=None):
    """Pixel count and bounding box per (basin, height) entry, and the basin boundary pairs.

    One pass over padded labels ``lp`` and heights ``hp`` (see
    :func:`_basin_tables`), each of ``nthreads`` threads on a band of rows
    of its own.  Entry ``offset[a - 1] + v - 1`` collects the pixels of
    basin ``a`` at height ``v``.  ``cap`` is the room for pairs per band
    (by default 1/16 of a band's pixels, at least 1024); a band with more
    pairs only counts them, and the pairs then come from a pass of their
    own (:func:`basin_boundaries`).  The result does not depend on
    ``nthreads`` or ``cap``.

    Returns
    -------
    table : (5, E) int64
        Per entry: pixel count, then the padded bounding box row0, col0,
        row1, col1 (inclusive); empty entries have count 0 and a box that
        holds nothing.
    a, b : (m,) int32
        The two labels of each adjacent pixel pair (8-neighbourhood) whose
        labels differ, a < b; pairs in scan order of their first pixel,
        then E, SW, S, SE, as in :func:`basin_boundaries`.
    level : (m,) int32
        min(h_p, h_q): the pair stays connected up to this height.
    p, q : (m,) int64
        Padded flat indices of the pixels in a and in b.
    """
    rows, cols = lp.shape
    nb_ = max(1, min(nthreads, rows - 2))
    ne = offset[-1]
    # per band, a table of its own and room for its pairs (allocated by
    # numpy, see kernel_basins; pages never written cost nothing)
    if cap is None:
        cap = max(1024, (rows * cols) // (16 * nb_))
    table = np.empty((nb_, 5, ne), dtype=np.int64)
    buf = np.empty((nb_, 5, cap), dtype=np.int64)
    counts = np.empty(rows, dtype=np.int64)
    npair = np.zeros(nb_, dtype=np.int64)
    _bands.run(_basin_tables, nb_, lp, hp, offset, table, buf, counts, npair)
    if npair.max() > cap:
        a, b, level, p, q = basin_boundaries(lp, hp, counts)
    else:
        total = int(npair.sum())
        a = np.empty(total, dtype=lp.dtype)
        b = np.empty(total, dtype=lp.dtype)
        level = np.empty(total, dtype=hp.dtype)
        p = np.empty(total, dtype=np.int64)
        q = np.empty(total, dtype=np.int64)
        _gather_pairs(buf, npair, a, b, level, p, q)
    return _merge_tables(table), a, b, level, p, q


@_jit
def _gather_pairs(buf, npair, a, b, level, p, q):
    """Copy the pairs of all bands, in band order, into ``a, b, level, p, q``."""
    m = 0
    for t in range(npair.shape[0]):
        for j in range(npair[t]):
            a[m] = buf[t, 0, j]
            b[m] = buf[t, 1, j]
            level[m] = buf[t, 2, j]
            p[m] = buf[t, 3, j]
            q[m] = buf[t, 4, j]
            m += 1


@_jit
def _merge_tables(table):
    nb_, _, ne = table.shape
    out = table[0].copy()
    for t in range(1, nb_):
        for e in range(ne):
            out[0, e] += table[t, 0, e]
            out[1, e] = min(out[1, e], table[t, 1, e])
            out[2, e] = min(out[2, e], table[t, 2, e])
            out[3, e] = max(out[3, e], table[t, 3, e])
            out[4, e] = max(out[4, e], table[t, 4, e])
    return out


@_jit
def _count_pairs(lr, ln, kk):
    """Boundary pairs of each inner pixel of a row with its forward neighbours E, SW, S, SE.

    ``lr`` and ``ln`` are the label rows at and below the row; the counts go
    to ``kk[1:cols - 1]`` (uint8) and their sum is returned.  Contiguous
    views indexed from 0 make the loop branch-free, which the compiler
    vectorises.
    """
    n = lr.shape[0] - 2
    x_ = lr[1:n + 1]
    e_ = lr[2:n + 2]
    sw = ln[0:n]
    s_ = ln[1:n + 1]
    se = ln[2:n + 2]
    o = kk[1:n + 1]
    m = np.int32(0)
    for j in range(n):
        x = x_[j]
        a1 = e_[j]
        a2 = sw[j]
        a3 = s_[j]
        a4 = se[j]
        k = np.int32((a1 != x) & (a1 != 0))
        k += np.int32((a2 != x) & (a2 != 0))
        k += np.int32((a3 != x) & (a3 != 0))
        k += np.int32((a4 != x) & (a4 != 0))
        k = k if x != 0 else np.int32(0)
        o[j] = np.uint8(k)
        m += k
    return m


@_jit
def _segment_starts(lr, hr, flags):
    """Mark in ``flags`` (uint8) the pixels of a row that start a segment (see :func:`_basin_tables`).

    Pixel c (2 <= c <= cols - 2) starts one where its label differs from
    that of c - 1, or where c - 1 does not start one and the steps of
    height into c - 1 and into c differ; the caller marks pixels 1 and
    cols - 1 (the right padding, an end marker).  Branch-free and
    vectorised, like :func:`_code_row`.
    """
    n = lr.shape[0] - 3
    l0 = lr[0:n]
    l1 = lr[1:n + 1]
    l2 = lr[2:n + 2]
    h0 = hr[0:n]
    h1 = hr[1:n + 1]
    h2 = hr[2:n + 2]
    f = flags[2:n + 2]
    for j in range(n):
        f[j] = (l2[j] != l1[j]) | ((l1[j] == l0[j]) & (h2[j] - h1[j] != h1[j] - h0[j]))


@_jit
def _basin_tables(lp, hp, offset, table, buf, counts, npair, t0, t1):
    """The pass behind :func:`basin_tables`, one band of rows per entry ``t0:t1`` of ``table``.

    A row is cut into segments of one label along which the height changes
    by a constant step (-1, 0 or +1: chessboard heights of neighbours
    differ by at most one; the step is 0 on plateaus and +-1 on the slopes
    next to walls), whose starts are marked by :func:`_segment_starts` and
    found eight at a time.  A plateau updates its entry once, a slope each
    of its entries.  A slope that starts at the same column with the same
    entries and length as one in the row above only adds a pixel to each
    entry and moves its bottom row: its columns are in the boxes already.
    Rows only grow within a band, so the top row of an entry is set by its
    first pixel and its bottom row is the current row.  Boundary pairs are
    counted per pixel (:func:`_count_pairs`) and collected from the words
    of eight counts that hold any.  Indices into rows are unsigned where
    that spares numba's checks for negative indices.
    """
    for t in range(t0, t1):  # the bands in threads (see _bands): no parallel loop to compile
        _basin_band(lp, hp, offset, table, buf, counts, npair, t)


@_jit
def _basin_band(lp, hp, offset, table, buf, counts, npair, t):
    """Band ``t`` of :func:`_basin_tables` (compiled apart: a parallel loop's body is compiled twice)."""
    rows, cols = lp.shape
    nb_ = table.shape[0]
    cap = buf.shape[2]
    step = (rows - 2 + nb_ - 1) // nb_
    ucols = np.uint64(cols)
    one = np.uint64(1)
    three = np.uint64(3)
    seven = np.uint64(7)
    cnt = table[t, 0]
    r0 = table[t, 1]
    c0 = table[t, 2]
    r1 = table[t, 3]
    c1 = table[t, 4]
    cnt[:] = 0
    r0[:] = rows
    c0[:] = cols
    r1[:] = -1
    c1[:] = -1
    ba = buf[t, 0]
    bb = buf[t, 1]
    bl = buf[t, 2]
    bp = buf[t, 3]
    bq = buf[t, 4]
    # segment start flags, read as 64-bit words; padded to whole words
    fw = np.zeros(cols // 8 + 2, dtype=np.uint64)
    flags = fw.view(np.uint8)
    # pair counts of the row, also read as words
    nkw = (cols + 7) // 8
    kw = np.zeros(nkw, dtype=np.uint64)
    kk = kw.view(np.uint8)
    # the slopes of the row above by start column: row, first entry, length * 3 + step + 1
    srow = np.full(cols, -1, dtype=np.int64)
    sent = np.zeros(cols, dtype=np.int64)
    slen = np.zeros(cols, dtype=np.int64)
    m = 0
    ra = 1 + t * step
    rb = min(1 + (t + 1) * step, rows - 1)
    if t == 0:
        counts[0] = 0
    if t == nb_ - 1:
        counts[rows - 1] = 0
    for r in range(ra, rb):
        lr = lp[r]
        ln = lp[r + 1]
        hr = hp[r]
        hn = hp[r + 1]
        ur = np.uint64(r)
        mrow = _count_pairs(lr, ln, kk)
        counts[r] = mrow
        if mrow == 0 or m + mrow > cap:
            m += mrow
        else:
            # the words of eight counts that hold any
            for wi in range(nkw):
                if kw[wi] == 0:
                    continue
                for c in range(max(8 * wi, 1), min(8 * wi + 8, cols - 1)):
                    if kk[c] == 0:
                        continue
                    x = lr[c]
                    i = ur * ucols + np.uint64(c)
                    hx = hr[c]
                    for k in range(4):
                        if k == 0:
                            j = i + one
                            y = lr[c + 1]
                            hy = hr[c + 1]
                        elif k == 1:
                            j = i + ucols - one
                            y = ln[c - 1]
                            hy = hn[c - 1]
                        elif k == 2:
                            j = i + ucols
                            y = ln[c]
                            hy = hn[c]
                        else:
                            j = i + ucols + one
                            y = ln[c + 1]
                            hy = hn[c + 1]
                        if y != x and y != 0:
                            bl[m] = min(hx, hy)
                            if x < y:
                                ba[m] = x
                                bb[m] = y
                                bp[m] = i
                                bq[m] = j
                            else:
                                ba[m] = y
                                bb[m] = x
                                bp[m] = j
                                bq[m] = i
                            m += 1
        _segment_starts(lr, hr, flags)
        flags[1] = 1
        flags[cols - 1] = 1
        c = one
        end = np.uint64(cols - 1)
        while c < end:
            # the next segment start after c
            e = c + one
            w = fw[e >> three] >> ((e & seven) << three)
            while w == 0:
                e = (e | seven) + one
                w = fw[e >> three]
            e += np.uint64(trailing_zeros(w)) >> three
            x = lr[c]
            if x == 0:
                c = e
                continue
            s = np.int64(c)
            n = np.int64(e - c)
            v = hr[c]
            f = offset[x - 1] + v - 1
            d = hr[c + one] - v if n > 1 else 0
            c = e
            if d == 0:
                cnt[f] += n
                r0[f] = min(r0[f], r)
                r1[f] = r
                c0[f] = min(c0[f], s)
                c1[f] = max(c1[f], s + n - 1)
                continue
            code = n * 3 + d + 1
            g = f if d > 0 else f - n + 1
            if srow[s] == r - 1 and sent[s] == g and slen[s] == code:
                for j in range(n):
                    cnt[g + j] += 1
                    r1[g + j] = r
            elif d > 0:
                for j in range(n):
                    cnt[g + j] += 1
                    r0[g + j] = min(r0[g + j], r)
                    r1[g + j] = r
                    c0[g + j] = min(c0[g + j], s + j)
                    c1[g + j] = max(c1[g + j], s + j)
            else:
                for j in range(n):
                    cnt[g + j] += 1
                    r0[g + j] = min(r0[g + j], r)
                    r1[g + j] = r
                    c0[g + j] = min(c0[g + j], s + n - 1 - j)
                    c1[g + j] = max(c1[g + j], s + n - 1 - j)
            srow[s] = r
            sent[s] = g
            slen[s] = code
    npair[t] = m


@_jit
def group_pixels(keys, pix, cols):
    """Split each key's pixels into 8-connected pieces.

    ``keys`` must be sorted, and ``pix`` (flat indices in an array ``cols``
    wide) sorted and unique within each key.  Returns a piece id per entry,
    numbered from 0 in key order.  The neighbours of a key's pixels are
    found by one merge-like sweep per direction.
    """
    m = keys.shape[0]
    parent = np.arange(m)
    piece = np.empty(m, dtype=np.int64)
    fwd = np.array([1, cols - 1, cols, cols + 1], dtype=np.int64)
    ptr = np.empty(4, dtype=np.int64)
    s = 0
    npiece = 0
    while s < m:
        e = s
        while e < m and keys[e] == keys[s]:
            e += 1
        # the targets pix[t] + fwd[k] grow with t: one pointer per direction
        ptr[:] = s
        for t in range(s, e):
            for k in range(4):
                target = pix[t] + fwd[k]
                lo = ptr[k]
                while lo < e and pix[lo] < target:
                    lo += 1
                ptr[k] = lo
                if lo < e and pix[lo] == target:
                    x = t
                    while parent[x] != x:
                        x = parent[x]
                    y = lo
                    while parent[y] != y:
                        y = parent[y]
                    if x < y:
                        parent[y] = x
                    elif y < x:
                        parent[x] = y
        for t in range(s, e):
            x = t
            while parent[x] != x:
                x = parent[x]
            parent[t] = x
            if x == t:
                piece[t] = npiece
                npiece += 1
            else:
                piece[t] = piece[x]
        s = e
    return piece


@_jit
def kruskal(nk, kernel_height, ea, eb, epass):
    """Branching tree of the kernels from basin edges sorted by pass height, descending.

    Compressed nodes 0..nk-1 are the kernels (basin label - 1); every union
    adds a merge node.  ``top`` is the highest layer index of each node:
    ``kernel_height - 1`` for kernels, ``pass - 1`` for merges.
    """
    uf = np.arange(nk)
    head = np.arange(nk)
    parent = np.full(2 * nk, -1, dtype=np.int64)
    top = np.empty(2 * nk, dtype=np.int64)
    for i in range(nk):  # a loop, not an array expression: that would compile a ufunc and its errors
        top[i] = kernel_height[i] - 1
    n = nk
    for e in range(ea.shape[0]):
        x = ea[e] - 1
        while uf[x] != x:
            uf[x] = uf[uf[x]]
            x = uf[x]
        y = eb[e] - 1
        while uf[y] != y:
            uf[y] = uf[uf[y]]
            y = uf[y]
        if x == y:
            continue
        top[n] = epass[e] - 1
        parent[head[x]] = n
        parent[head[y]] = n
        uf[y] = x
        head[x] = n
        n += 1
    return parent[:n], top[:n]


@_jit
def expand_tree(cparent, ctop, nk, offset):
    """Expand a branching tree into one node per component per layer.

    Compressed node c covers layers ``bottom[c]..ctop[c]`` (bottom is one
    above its parent's top; a merge at the same layer as its parent covers
    nothing and is spliced out).  Full nodes of c are numbered from its top
    layer down.  Also fills ``lookup[offset[a] + t]``: the full node that holds
    kernel a at layer t.
    """
    nc = cparent.shape[0]
    bottom = np.zeros(nc, dtype=np.int64)
    for c in range(nc):
        if cparent[c] >= 0:
            bottom[c] = ctop[cparent[c]] + 1
    count = np.maximum(ctop - bottom + 1, 0)
    start = np.zeros(nc + 1, dtype=np.int64)
    for c in range(nc):
        start[c + 1] = start[c] + count[c]
    n = start[nc]
    level = np.empty(n, dtype=np.int32)
    parent = np.empty(n, dtype=np.int64)
    for c in range(nc):
        if count[c] == 0:
            continue
        anc = cparent[c]
        while anc >= 0 and count[anc] == 0:
            anc = cparent[anc]
        for t in range(count[c]):
            i = start[c] + t
            level[i] = ctop[c] - t
            if t + 1 < count[c]:
                parent[i] = i + 1
            elif anc >= 0:
                parent[i] = start[anc]
            else:
                parent[i] = -1
    lookup = np.empty(offset[nk], dtype=np.int64)
    for a in range(nk):
        c = a
        while c >= 0:
            for t in range(count[c]):
                lvl = ctop[c] - t
                lookup[offset[a] + lvl] = start[c] + t
            c = cparent[c]
    return level, parent, start, count, lookup


@_jit
def accumulate_tree(level, parent, own, own_bbox, leaf, leaf_height, leaf_rep):
    """Subtree sums of areas, bounding boxes and the highest kernel, bottom-up."""
    n = level.shape[0]
    # children are higher than their parents: visit nodes by level, highest
    # first (a counting sort; levels are small integers)
    top = 0
    for i in range(n):
        top = max(top, level[i])
    first = np.zeros(top + 2, dtype=np.int64)
    for i in range(n):
        first[top - level[i] + 1] += 1
    for v in range(top + 1):
        first[v + 1] += first[v]
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        k = top - level[i]
        order[first[k]] = i
        first[k] += 1
    area = own.copy()
    bbox = own_bbox.copy()
    peak = np.zeros(n, dtype=np.int32)
    rep = np.zeros((n, 2), dtype=np.int64)
    for k in range(leaf.shape[0]):
        peak[leaf[k]] = leaf_height[k]
        rep[leaf[k], 0] = leaf_rep[k, 0]
        rep[leaf[k], 1] = leaf_rep[k, 1]
    for j in range(n):
        i = order[j]
        p = parent[i]
        if p < 0:
            continue
        area[p] += area[i]
        bbox[p, 0] = min(bbox[p, 0], bbox[i, 0])
        bbox[p, 1] = min(bbox[p, 1], bbox[i, 1])
        bbox[p, 2] = max(bbox[p, 2], bbox[i, 2])
        bbox[p, 3] = max(bbox[p, 3], bbox[i, 3])
        if peak[i] > peak[p]:
            peak[p] = peak[i]
            rep[p, 0] = rep[i, 0]
            rep[p, 1] = rep[i, 1]
    return area, bbox, peak, rep


@_jit
def reduce_bbox(lookup, table, n):
    """Pixel counts and bounding boxes of (basin, height) entries per full node.

    ``table`` is the (5, E) entry table of :func:`basin_tables`: count, then
    row0, col0, row1, col1.
    """
    own = np.zeros(n, dtype=np.int64)
    out = np.empty((n, 4), dtype=np.int64)
    out[:, 0] = np.iinfo(np.int64).max
    out[:, 1] = np.iinfo(np.int64).max
    out[:, 2] = -1
    out[:, 3] = -1
    count = table[0]
    for e in range(lookup.shape[0]):
        if count[e] == 0:
            continue
        i = lookup[e]
        own[i] += count[e]
        out[i, 0] = min(out[i, 0], table[1, e])
        out[i, 1] = min(out[i, 1], table[2, e])
        out[i, 2] = max(out[i, 2], table[3, e])
        out[i, 3] = max(out[i, 3], table[4, e])
    return own, out


@_jit
def _ray_exit(fp, y0, x0, dy, dx, limit):
    """Distance along a ray from (y0, x0) to the first blocked pixel of a padded mask.

    Exact grid traversal (Amanatides and Woo); coordinates are unpadded
    continuous (row, col), so pixel (r, c) covers [r, r+1) x [c, c+1).  The
    walk stops once the distance reaches ``limit`` and returns a value
    ``>= limit`` then.
    """
    r = int(np.floor(y0))
    c = int(np.floor(x0))
    inf = 1e300
    if dy > 1e-12:
        sr, tr, dr = 1, (r + 1 - y0) / dy, 1.0 / dy
    elif dy < -1e-12:
        sr, tr, dr = -1, (r - y0) / dy, -1.0 / dy
    else:
        sr, tr, dr = 0, inf, inf
    if dx > 1e-12:
        sc, tc, dc = 1, (c + 1 - x0) / dx, 1.0 / dx
    elif dx < -1e-12:
        sc, tc, dc = -1, (c - x0) / dx, -1.0 / dx
    else:
        sc, tc, dc = 0, inf, inf
    while True:
        if tr < tc:
            t = tr
            r += sr
            tr += dr
        else:
            t = tc
            c += sc
            tc += dc
        if not fp[r + 1, c + 1] or t >= limit:
            return t


@_jit
def _chord(fp, y, x, th, limit):
    """Length of the chord of free space through (y, x) at angle th, and its two half-lengths.

    Stops early (returning a length ``>= limit``) once the chord is known to be
    at least ``limit`` long.
    """
    uy = np.sin(th)
    ux = np.cos(th)
    t1 = _ray_exit(fp, y, x, uy, ux, limit)
    if t1 >= limit:
        return t1, t1, 0.0
    t2 = _ray_exit(fp, y, x, -uy, -ux, limit - t1)
    return t1 + t2, t1, t2


def relabel(labels, lut):
    """``lut[labels]`` for a 2-D label array, in parallel over rows.

    The result is allocated by numpy (see :func:`kernel_basins`).
    """
    return _relabel(labels, lut, np.empty(labels.shape, dtype=lut.dtype))


@_pjit
def _relabel(labels, lut, out):
    rows, cols = labels.shape
    for r in nb.prange(rows):
        for c in range(cols):
            out[r, c] = lut[labels[r, c]]
    return out
