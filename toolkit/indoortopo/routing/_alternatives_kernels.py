"""Compiled searches behind :mod:`indoortopo.routing.alternatives`.

Same graph and conventions as :mod:`indoortopo.routing._kernels` (padded
flat height array, direction codes N, NE, E, SE, S, SW, W, NW, exact bucket
Dijkstra with lazy deletion, settled distances stored negated, ``-inf`` on
blocked pixels), with two additions:

* **penalised weights**: the weight of a step ``u -> v`` is multiplied by
  ``(f(u) + f(v)) / 2`` with the per-pixel factor ``f(p) = pm[p] *
  cm[lab[p]]`` (a pixel factor ``pm`` and a factor ``cm`` per threshold
  component ``lab``; either may be switched off by passing an empty
  array).  Factors are >= 1, so the bucket width (below the smallest
  unpenalised weight) stays exact; the caller sizes the bucket ring for the
  largest factor.
* **full trees**: the search can continue past the goal, up to a bound on
  the distance (``factor`` times the goal's distance, or a given bound), so
  that it leaves the whole forward or backward shortest-path tree of the
  pruned region in ``dist`` / ``parent`` (the plateau method).

:func:`plateaus` extracts the maximal subpaths shared by a forward and a
backward tree.
"""

import numba as nb
import numpy as np

from ._kernels import offsets, pop_unsettled, push

__all__ = []

_jit = nb.njit(cache=True, nogil=True)


@_jit
def search(hp, wtab, width, src, dst, factor, bound, inv_delta, nbuckets, corner_cutting,
           pm, lab, cm, allow, other, other_default, hsrc, hstep, dist, parent, head, pool_node,
           pool_next):
    """Bucket Dijkstra from ``src`` with optional penalties and a distance bound.

    Parameters
    ----------
    hp, wtab, width, inv_delta, nbuckets, corner_cutting, dist, parent, head, pool_node, pool_next
        As for :func:`indoortopo.routing._kernels.bucket_dijkstra`
        (``nbuckets`` must cover the largest penalised weight).
    src : int
        Flat index of the start.
    dst : int
        Flat index of the goal, or -1 for none.
    factor : float
        With a goal: 0 stops when the goal is settled; > 0 continues up to
        ``factor`` times the goal's distance (a pruned full tree).
    bound : float
        Settle no node farther than this (``np.inf``: no bound).
    pm : float64 (n,) or (0,)
        Pixel penalty factors (>= 1); empty: none.
    lab, cm : int32 (n,) or (0,), float64 (c,)
        Component label of every pixel and the penalty factor of every
        label; ``lab`` empty: none.
    allow : uint8 (n,) or (0,)
        Search only pixels with ``allow != 0``; empty: all.
    other, other_default : float64 (n,) or (0,), float
        Distances of the opposite search (settled ones negated); a step to
        ``v`` is pruned when its distance plus a lower bound of ``v``'s
        opposite distance (``-other[v]`` if settled there, else
        ``other_default``) exceeds ``bound``.  Empty: no pruning.
    hsrc, hstep : int, float64 (3,) or (0,)
        A second lower bound of the opposite distance: the octile distance
        from ``v`` to pixel ``hsrc`` with steps ``hstep = (row step, column
        step, diagonal step)`` (exact on an empty grid, so a lower bound of
        the plain-weighted distance); the larger of the two bounds prunes.
        Empty: none.

    Returns
    -------
    found : bool
        The goal was settled.
    lo, hi : int
        Range of flat indices whose ``dist`` changed.
    settled : int
        Settled nodes, or -1 when the pool was too small.
    goal_dist : float
        The goal's distance (inf if not found).
    """
    off = offsets(width)
    use_pm = pm.shape[0] > 0
    use_lab = lab.shape[0] > 0
    use_allow = allow.shape[0] > 0
    use_other = other.shape[0] > 0
    use_h = hstep.shape[0] > 0
    hr = hsrc // width
    hc = hsrc % width
    lo = src
    hi = src
    settled = 0
    top = 0
    cur = 0
    pending = 0
    found = False
    goal_dist = np.inf
    u = src
    du = 0.0
    dist[src] = -0.0
    while True:
        settled += 1
        if u == dst:
            found = True
            goal_dist = du
            if factor <= 0.0:
                break
            nb_ = factor * du
            if nb_ < bound:
                bound = nb_
        hu = hp[u]
        fu = 1.0
        if use_pm:
            fu = pm[u]
        if use_lab:
            fu *= cm[lab[u]]
        for k in range(8):
            v = u + off[k]
            hv = hp[v]
            if hv == 0:
                continue
            if (k & 1) and not corner_cutting:
                if hp[u + off[k - 1]] == 0 or hp[u + off[(k + 1) & 7]] == 0:
                    continue
            w = wtab[k, hu + hv]
            if use_pm or use_lab:
                fv = 1.0
                if use_pm:
                    fv = pm[v]
                if use_lab:
                    fv *= cm[lab[v]]
                w *= 0.5 * (fu + fv)
            nd = du + w
            if nd < dist[v]:
                if use_allow and allow[v] == 0:
                    continue
                if use_other or use_h:
                    lb = 0.0
                    if use_other:
                        o = other[v]
                        lb = -o if (o <= 0.0 and o != -np.inf) else other_default
                    if use_h:
                        dr = abs(v // width - hr)
                        dc = abs(v % width - hc)
                        m = min(dr, dc)
                        lh = m * hstep[2] + (dr - m) * hstep[0] + (dc - m) * hstep[1]
                        if lh > lb:
                            lb = lh
                    if nd + lb > bound:
                        continue
                lo, hi, top = push(v, nd, k, dist, parent, lo, hi, inv_delta, nbuckets,
                                   head, pool_node, pool_next, top)
                if top < 0:
                    return False, lo, hi, -1, np.inf
                pending += 1
        u, cur, pending = pop_unsettled(dist, cur, pending, nbuckets, head, pool_node, pool_next)
        if u < 0:
            break
        du = dist[u]
        if du > bound:
            break
        dist[u] = -du
    return found, lo, hi, settled, goal_dist


@_jit
def path_cost(hp, wtab, width, path):
    """Sum of the unpenalised weights along a flat path, and the prefix sums (len(path),)."""
    off = offsets(width)
    n = path.shape[0]
    cum = np.zeros(n, dtype=np.float64)
    for i in range(1, n):
        d = path[i] - path[i - 1]
        k = 0
        for j in range(8):
            if off[j] == d:
                k = j
                break
        cum[i] = cum[i - 1] + wtab[k, hp[path[i - 1]] + hp[path[i]]]
    return cum


@_jit
def plateaus(df, pf, db, pb, width, lo, hi, bound, src, dst):
    """Maximal subpaths shared by a forward tree (from ``src``) and a backward tree (from ``dst``).

    An edge ``u -> v`` is a plateau edge when ``u`` is ``v``'s parent in the
    forward tree and ``v`` is ``u``'s parent in the backward tree (both
    settled, ``d_f + d_b <= bound``).  Every node has at most one plateau
    edge in and one out, so plateaus are disjoint simple paths.

    Returns
    -------
    first, last : int64 (p,)
        Flat index of the first and last node of each plateau (>= 1 edge).
    edges : int64 (p,)
        Edges on each plateau.
    plateau_cost : float64 (p,)
        Forward distance of ``last`` minus that of ``first``.
    via_cost : float64 (p,)
        ``d_f + d_b`` on the plateau (the cost of its via path).
    """
    off = offsets(width)
    m = hi - lo + 1
    nxt = np.full(m, -1, dtype=np.int64)
    has_in = np.zeros(m, dtype=np.bool_)
    for v in range(lo, hi + 1):
        a = df[v]
        b = db[v]
        if not (a <= 0.0 and b <= 0.0) or a == -np.inf or b == -np.inf:
            continue
        if -a - b > bound or v == src:
            continue
        u = v - off[pf[v]]
        if u == dst or u < lo or u > hi:
            continue
        bu = db[u]
        if bu <= 0.0 and bu != -np.inf and u - off[pb[u]] == v:
            nxt[u - lo] = v
            has_in[v - lo] = True
    count = 0
    for i in range(m):
        if nxt[i] >= 0 and not has_in[i]:
            count += 1
    first = np.empty(count, dtype=np.int64)
    last = np.empty(count, dtype=np.int64)
    edges = np.empty(count, dtype=np.int64)
    pcost = np.empty(count, dtype=np.float64)
    vcost = np.empty(count, dtype=np.float64)
    j = 0
    for i in range(m):
        if nxt[i] >= 0 and not has_in[i]:
            a = lo + i
            e = 0
            b = a
            while nxt[b - lo] >= 0:
                b = nxt[b - lo]
                e += 1
            first[j] = a
            last[j] = b
            edges[j] = e
            pcost[j] = df[a] - df[b]  # negated distances: -df[b] - (-df[a])
            vcost[j] = -df[b] - db[b]
            j += 1
    return first, last, edges, pcost, vcost


@_jit
def ellipse(df, db, lo, hi, df_default, bound, allow):
    """Set ``allow`` on pixels with (forward bound) + backward distance <= ``bound``; returns the count.

    ``db`` is a settled backward tree; the forward distance is ``-df[v]`` where
    settled and ``df_default`` (a lower bound) elsewhere.
    """
    count = 0
    for v in range(lo, hi + 1):
        b = db[v]
        if not (b <= 0.0) or b == -np.inf:
            continue
        a = df[v]
        lb = -a if a <= 0.0 else df_default
        if lb - b <= bound:
            allow[v] = 1
            count += 1
    return count


@_jit
def penalised_cost(hp, wtab, width, path, pm, lab, cm):
    """Cost of a flat path under the penalised weights of :func:`search` (``lab`` may be empty)."""
    off = offsets(width)
    use_lab = lab.shape[0] > 0
    total = 0.0
    for i in range(1, path.shape[0]):
        u = path[i - 1]
        v = path[i]
        d = v - u
        k = 0
        for j in range(8):
            if off[j] == d:
                k = j
                break
        fu = pm[u]
        fv = pm[v]
        if use_lab:
            fu *= cm[lab[u]]
            fv *= cm[lab[v]]
        total += wtab[k, hp[u] + hp[v]] * 0.5 * (fu + fv)
    return total



@_jit
def _band_walk(hp, width, path, radius, cap, mark, stamp, out):
    """Visit the band once (see :func:`band_pixels`); store into ``out`` when it is not empty."""
    n = hp.shape[0]
    store = out.shape[0] > 0
    count = 0
    last = -1
    last_r = -1
    for i in range(path.shape[0]):
        p = path[i]
        pc = p % width
        r = radius
        if r < 0:
            r = min(np.int64(hp[p]), cap)
        if last >= 0 and i < path.shape[0] - 1:
            # a square whose centre is within a quarter of the last one's radius adds only a
            # thin strip: skip it (the band is then at least 3/4 of the radius wide)
            dr_ = abs(p // width - last // width)
            dc_ = abs(pc - last % width)
            if max(dr_, dc_) * 4 <= last_r and r <= last_r:
                continue
        last = p
        last_r = r
        c0 = max(-r, -pc)
        c1 = min(r, width - 1 - pc)
        for dr in range(-r, r + 1):
            base = p + dr * width
            if base < 0 or base >= n:
                continue
            for dc in range(c0, c1 + 1):
                q = base + dc
                if hp[q] == 0 or mark[q] == stamp:
                    continue
                mark[q] = stamp
                if store:
                    out[count] = q
                count += 1
    return count


@_jit
def band_pixels(hp, width, path, radius, cap, mark, stamp):
    """Flat indices of the free pixels of the band around ``path``, each once.

    The band holds every free pixel within chessboard distance ``r`` of a
    path pixel, ``r = radius`` when ``radius >= 0``, else the path pixel's
    own height (its clearance: across a corridor the band then reaches from
    wall to wall) capped at ``cap``.  ``mark`` (int32, n) records visits
    with the stamps ``stamp`` and ``stamp + 1`` (two passes: count, then
    fill); the caller's next stamp must be above ``stamp + 1``.  Squares
    centred within a quarter of the radius of the last one taken are
    skipped (they add a thin strip), so the band reaches at least three
    quarters of the radius from every path pixel and costs about
    ``8 r`` visits per path pixel instead of ``(2 r + 1)²``.
    """
    empty = np.empty(0, np.int64)
    count = _band_walk(hp, width, path, radius, cap, mark, stamp, empty)
    out = np.empty(count, np.int64)
    _band_walk(hp, width, path, radius, cap, mark, stamp + 1, out)
    return out
