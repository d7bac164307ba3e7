"""Compiled shortest-path search behind :mod:`indoortopo.routing`.

The graph is the 8-connected grid of free pixels, stored like the other
kernels on a *padded* C-contiguous height array (a ring of blocked pixels,
height 0, around the plan), so neighbour access needs no bounds check.  Flat
indices are indices into the padded array.  Direction codes 0..7 are N, NE,
E, SE, S, SW, W, NW (as in :mod:`indoortopo.topology._kernels`); odd codes are
diagonal steps.

The search is an *exact bucket Dijkstra* (Dial 1969 with real weights): the
tentative distances are kept in buckets of width ``delta`` strictly below the
smallest edge weight.  When the lowest non-empty bucket ``[k delta, (k + 1)
delta)`` is reached, every node in it is final, because any path through
another unsettled node has length at least ``k delta + w_min > (k + 1)
delta``; so the nodes of a bucket are settled in any order and no heap is
needed.  All tentative distances lie within ``w_max`` of the current one,
so ``floor(w_max / delta) + 2`` buckets used as a ring suffice.  Buckets are
singly linked lists in an entry pool with lazy deletion: lowering a node's
distance pushes a new entry, and an entry whose node is already settled is
skipped when popped.  A settled node's distance is stored negated and
blocked pixels hold ``-inf``, so one comparison ``new < dist[v]`` rejects
walls, settled nodes and non-improvements alike.  The search stops when the
goal is settled.

Work arrays (``dist``, ``parent``, ``head`` and the pool) are allocated once
per router and reused: a query returns the range of flat indices it touched
and :func:`reset` restores only that range.

References
----------
.. [1] R. B. Dial, "Algorithm 360: shortest-path forest with topological
   ordering", Commun. ACM 12(11), 1969. :doi:`10.1145/363269.363610`
"""

import numba as nb
import numpy as np

__all__ = []

_jit = nb.njit(cache=True, nogil=True)


@_jit
def offsets(width):
    """Flat offsets of the 8 neighbours N, NE, E, SE, S, SW, W, NW in a padded array."""
    return np.array(
        [-width, -width + 1, 1, width + 1, width, width - 1, -1, -width - 1], dtype=np.int64
    )


@_jit
def push(v, nd, k, dist, parent, lo, hi, inv_delta, nbuckets, head, pool_node, pool_next, top):
    """Lower node ``v``'s distance to ``nd``, reached by direction ``k``, and queue it.

    Widens the touched range ``lo..hi`` when ``v`` is reached for the first
    time and pushes a pool entry onto the bucket of ``nd``.  Returns the new
    ``(lo, hi, top)``; ``top`` is -1 when the pool is full (the caller
    returns, the router grows the pool and searches again).
    """
    if dist[v] == np.inf:
        if v < lo:
            lo = v
        elif v > hi:
            hi = v
    dist[v] = nd
    parent[v] = k
    if top == pool_node.shape[0]:
        return lo, hi, -1
    b = np.int64(nd * inv_delta) % nbuckets
    pool_node[top] = v
    pool_next[top] = head[b]
    head[b] = top
    return lo, hi, top + 1


@_jit
def pop_unsettled(dist, cur, pending, nbuckets, head, pool_node, pool_next):
    """The first unsettled node of the lowest non-empty bucket from bucket ``cur`` on.

    Pops entries (lazy deletion: an entry of a settled node, ``dist <= 0``,
    is dropped).  Returns ``(u, cur, pending)``; ``u`` is -1 when no entry
    is left.
    """
    while pending > 0:
        b = cur % nbuckets
        e = head[b]
        if e < 0:
            cur += 1
            continue
        head[b] = pool_next[e]
        pending -= 1
        w = pool_node[e]
        if dist[w] > 0.0:
            return w, cur, pending
    return -1, cur, pending


@_jit
def bucket_dijkstra(hp, wtab, width, src, dst, inv_delta, nbuckets, corner_cutting,
                    dist, parent, head, pool_node, pool_next):
    """Shortest path from ``src`` to ``dst`` on the padded height grid ``hp`` (flat).

    Parameters
    ----------
    hp : int32 (n,)
        Flattened padded height map; 0 = blocked.
    wtab : float64 (8, s_max + 1)
        Weight of a step in direction k between pixels of heights summing to s.
    width : int
        Columns of the padded array.
    src, dst : int
        Flat indices of start and goal (free pixels, different).
    inv_delta : float
        1 / bucket width; the width is strictly below the smallest weight in ``wtab``.
    nbuckets : int
        Ring size, at least ``floor(max weight * inv_delta) + 2``.
    corner_cutting : bool
        Allow a diagonal step when an orthogonal neighbour on its side is blocked.
    dist : float64 (n,)
        +inf on free and -inf on blocked pixels on entry (within the range a
        previous query touched, :func:`reset` restores this).  A settled
        node's distance is stored negated (<= 0), so that the single test
        ``new < dist[v]`` rejects blocked and settled neighbours alike.
    parent : uint8 (n,)
        Receives the direction code of the step into every reached node.
    head : int (nbuckets,)
        All -1 on entry: the first pool entry of each bucket.
    pool_node, pool_next : int (m,)
        Entry pool of the buckets (singly linked lists, lazy deletion: an
        entry whose node is already settled is skipped).

    Returns
    -------
    found : bool
    lo, hi : int
        Range of flat indices whose ``dist`` was changed.
    settled : int
        Number of settled nodes, or -1 if the pool was too small (reset,
        grow it and search again).
    """
    off = offsets(width)
    lo = src
    hi = src
    settled = 0
    top = 0
    cur = 0
    pending = 0
    found = False
    u = src
    du = 0.0
    dist[src] = -0.0
    while True:
        # settle u (final: it came from the lowest non-empty bucket)
        settled += 1
        if u == dst:
            found = True
            break
        hu = hp[u]
        for k in range(8):
            v = u + off[k]
            hv = hp[v]
            if (k & 1) and not corner_cutting:
                if hp[u + off[k - 1]] == 0 or hp[u + off[(k + 1) & 7]] == 0:
                    continue
            nd = du + wtab[k, hu + hv]
            if nd < dist[v]:  # false for blocked (-inf) and settled (<= 0) nodes
                lo, hi, top = push(v, nd, k, dist, parent, lo, hi, inv_delta, nbuckets,
                                   head, pool_node, pool_next, top)
                if top < 0:
                    return False, lo, hi, -1
                pending += 1
        u, cur, pending = pop_unsettled(dist, cur, pending, nbuckets, head, pool_node, pool_next)
        if u < 0:
            break
        du = dist[u]
        dist[u] = -du
    if found:
        dist[dst] = -dist[dst]
    return found, lo, hi, settled


@_jit
def reset(dist, head, lo, hi):
    """Restore ``dist`` (+inf on free, -inf on blocked) on lo..hi and empty the buckets."""
    for i in range(lo, hi + 1):
        if dist[i] != -np.inf:
            dist[i] = np.inf
    for i in range(head.shape[0]):
        head[i] = -1


@_jit
def trace(parent, width, src, dst):
    """Flat indices of the path src -> dst, following the parent direction codes."""
    off = offsets(width)
    n = 1
    u = dst
    while u != src:
        u -= off[parent[u]]
        n += 1
    path = np.empty(n, dtype=np.int64)
    u = dst
    for i in range(n - 1, -1, -1):
        path[i] = u
        if i > 0:
            u -= off[parent[u]]
    return path
