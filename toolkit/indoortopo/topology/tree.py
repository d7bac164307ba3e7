"""The component tree of the contraction pyramid (its Reeb-graph view).

Every 8-connected component of every layer is a node; a node's parent is the
component of the layer below that contains it.  Going up, components shrink
and split; a *kernel* is a component at its top layer (a leaf), and the
*maximal component* of a kernel is the lowest ancestor that never splits on
the way up, i.e. the lowest node whose subtree holds that kernel alone.
"""

import json
from dataclasses import dataclass, field
from functools import cached_property
from xml.sax.saxutils import escape

import numba
import numpy as np

from . import _kernels
from .pyramid import Pyramid

__all__ = ["ComponentTree", "component_tree"]


@dataclass(frozen=True, eq=False)
class ComponentTree:
    """Component tree of a :class:`~indoortopo.topology.pyramid.Pyramid`.

    Node arrays have one entry per component of every layer (``n`` nodes);
    kernel arrays one entry per kernel (``k`` kernels).  Kernel ``j`` is the
    basin labelled ``j + 1`` in :attr:`basins`.

    Attributes
    ----------
    level : ndarray of int32, shape (n,)
        Layer index ``tau`` of the node: the node is a component of ``height > tau``.
    area : ndarray of int64, shape (n,)
        Number of pixels of the component.
    parent : ndarray of int64, shape (n,)
        Parent node, -1 for the components of layer 0 (the roots).
    rep : ndarray of int64, shape (n, 2)
        (row, col) of a pixel of the component: a pixel of its highest kernel.
    bbox : ndarray of int64, shape (n, 4)
        ``row0, col0, row1, col1`` with exclusive ends, like slices.
    peak : ndarray of int32, shape (n,)
        Highest height inside the component.
    kernels : ndarray of int64, shape (k,)
        Node of each kernel (the leaves).
    maximal : ndarray of int64, shape (k,)
        Node of each kernel's maximal component.
    basins : ndarray of int32, shape (rows, cols)
        The kernel (1..k) whose steepest ascent reaches each free pixel; 0 on
        blocked pixels.  Each maximal component is the part of its basin above
        the layer where it merges.
    basin_area : ndarray of int64, shape (k,)
        Pixels of each kernel's basin.
    edges : ndarray of int64, shape (e, 3)
        Touching basins ``a, b`` (labels, ``a < b``) and their pass height: the
        highest height ``t`` such that both lie in one component of ``height >= t``
        through this contact.
    """

    level: np.ndarray
    area: np.ndarray
    parent: np.ndarray
    rep: np.ndarray
    bbox: np.ndarray
    peak: np.ndarray
    kernels: np.ndarray
    maximal: np.ndarray
    basins: np.ndarray
    basin_area: np.ndarray
    edges: np.ndarray
    _pairs: tuple = field(repr=False)
    _padded_basins: np.ndarray = field(repr=False, default=None)  # ``basins`` with its ring of zeros

    @property
    def n_nodes(self):
        return int(self.level.shape[0])

    @property
    def n_kernels(self):
        return int(self.kernels.shape[0])

    @property
    def roots(self):
        """Nodes of layer 0 (one per connected part of the free space)."""
        return np.flatnonzero(self.parent < 0)

    @cached_property
    def _children(self):
        has = self.parent >= 0
        order = np.argsort(self.parent[has], kind="stable")
        kids = np.flatnonzero(has)[order]
        ptr = np.zeros(self.n_nodes + 1, dtype=np.int64)
        np.add.at(ptr, self.parent[has] + 1, 1)
        return np.cumsum(ptr), kids

    def children(self, node):
        """Child nodes (components of the next layer up) of ``node``."""
        ptr, kids = self._children
        return kids[ptr[node]:ptr[node + 1]]

    def kernel_level(self):
        """ndarray of int32, shape (k,): the top layer index of each kernel."""
        return self.level[self.kernels]

    def merge_level(self):
        """ndarray of int32, shape (k,): layer index of each kernel's maximal component."""
        return self.level[self.maximal]

    def to_dict(self):
        """The tree as plain data (nodes with attributes, parent links) for JSON."""
        is_kernel = np.zeros(self.n_nodes, dtype=bool)
        is_kernel[self.kernels] = True
        is_max = np.zeros(self.n_nodes, dtype=bool)
        is_max[self.maximal] = True
        nodes = [
            {"id": i, "level": int(self.level[i]), "area": int(self.area[i]),
             "parent": int(self.parent[i]), "row": int(self.rep[i, 0]), "col": int(self.rep[i, 1]),
             "bbox": [int(v) for v in self.bbox[i]], "peak": int(self.peak[i]),
             "kernel": bool(is_kernel[i]), "maximal": bool(is_max[i])}
            for i in range(self.n_nodes)
        ]
        return {
            "directed": True,
            "description": "component tree of the contraction pyramid; level = layer index tau "
                           "(component of height > tau), edges point from parent to child",
            "nodes": nodes,
            "edges": [{"source": int(p), "target": i} for i, p in enumerate(self.parent) if p >= 0],
        }

    def to_json(self):
        """The tree as a JSON string (see :meth:`to_dict`)."""
        return json.dumps(self.to_dict(), indent=None, separators=(",", ":"))

    def to_graphml(self):
        """The tree as a GraphML document (string), readable by networkx, Gephi and yEd."""
        keys = [("level", "int"), ("area", "long"), ("row", "int"), ("col", "int"),
                ("peak", "int"), ("kernel", "boolean"), ("maximal", "boolean")]
        d = self.to_dict()
        out = ['<?xml version="1.0" encoding="UTF-8"?>',
               '<graphml xmlns="http://graphml.graphdrawing.org/xmlns">']
        out += [f'<key id="{k}" for="node" attr.name="{k}" attr.type="{t}"/>' for k, t in keys]
        out.append(f'<graph id="{escape("component_tree")}" edgedefault="directed">')
        for n in d["nodes"]:
            data = "".join(
                f'<data key="{k}">{str(n[k]).lower() if t == "boolean" else n[k]}</data>'
                for k, t in keys
            )
            out.append(f'<node id="n{n["id"]}">{data}</node>')
        out += [f'<edge source="n{e["source"]}" target="n{e["target"]}"/>' for e in d["edges"]]
        out += ["</graph>", "</graphml>"]
        return "\n".join(out) + "\n"


def component_tree(pyramid):
    """Build the component tree of a contraction pyramid.

    Parameters
    ----------
    pyramid : Pyramid

    Returns
    -------
    ComponentTree

    Notes
    -----
    Instead of labelling every layer, the tree is built from streaming passes
    over the pixels.  Every free pixel points to its highest strictly higher
    8-neighbour; plateaus are resolved by a breadth-first search from their
    exits, and plateaus without an exit are the kernels (regional maxima).
    Following the pointers labels every pixel with its kernel's *basin*.  For
    touching basins the pass height is the highest ``min(h_p, h_q)`` over
    adjacent pixel pairs across their boundary; two kernels share a component
    of layer ``tau`` exactly when a chain of touching basins with pass heights
    above ``tau`` joins them, so processing basin contacts by decreasing pass
    height with a union-find (Kruskal) gives the branching structure, and a
    component at layer ``tau`` is the union of its basins' pixels higher than
    ``tau``.  Areas and bounding boxes come from one histogram of (basin,
    height) pairs.  All passes are O(rows * cols); the tree adds
    O(sum of kernel heights).  This is the max-tree of the height map
    (Salembier et al. 1998), computed through its watershed basins.

    References
    ----------
    .. [1] P. Salembier, A. Oliveras and L. Garrido, "Antiextensive connected
       operators for image and sequence processing", IEEE Trans. Image
       Processing 7(4), 1998. :doi:`10.1109/83.663500`

    Examples
    --------
    Two 5 x 5 rooms joined by a one-pixel door: two kernels, which merge in
    layer 0.

    >>> import numpy as np
    >>> from indoortopo.topology.pyramid import contraction_pyramid
    >>> free = np.zeros((7, 13), dtype=bool)
    >>> free[1:6, 1:6] = free[1:6, 7:12] = True
    >>> free[3, 6] = True
    >>> tree = component_tree(contraction_pyramid(free))
    >>> tree.n_kernels, tree.kernel_level().tolist(), tree.merge_level().tolist()
    (2, [2, 2], [1, 1])
    >>> [int(tree.area[r]) for r in tree.roots]
    [51]
    """
    if not isinstance(pyramid, Pyramid):
        raise TypeError(f"pyramid must be an indoortopo Pyramid, got {type(pyramid).__name__}")
    hp = pyramid._padded
    lab, kh, _, krep = _kernels.kernel_basins(hp)
    nk = kh.shape[0]
    offset = np.zeros(nk + 1, dtype=np.int64)
    np.cumsum(kh, out=offset[1:])
    table, a, b, lvl, p, q = _kernels.basin_tables(lab, hp, offset, numba.get_num_threads())
    hist = table[0]
    ea, eb, passes = _contacts(a, b, lvl, nk)
    # decreasing pass, ties in key order (a stable sort, as one integer key: faster)
    by_pass = np.argsort(-passes.astype(np.int64) * max(passes.size, 1) + np.arange(passes.size))
    cparent, ctop = _kernels.kruskal(nk, kh.astype(np.int64), ea[by_pass], eb[by_pass],
                                     passes[by_pass].astype(np.int64))
    level, parent, start, count, lookup = _kernels.expand_tree(cparent, ctop, nk, offset)
    own, obox = _kernels.reduce_bbox(lookup, table, level.shape[0])
    kernels = start[:nk]
    area, bbox, peak, rep = _kernels.accumulate_tree(level, parent, own, obox, kernels, kh, krep)
    bbox = bbox - 1
    bbox[:, 2:] += 1
    return ComponentTree(
        level=level, area=area, parent=parent, rep=rep - 1, bbox=bbox, peak=peak,
        kernels=kernels, maximal=start[:nk] + count[:nk] - 1,
        basins=lab[1:-1, 1:-1], basin_area=np.add.reduceat(hist, offset[:-1]) if nk else hist[:0],
        edges=np.stack([ea, eb, passes.astype(np.int64)], axis=1),
        _pairs=(a, b, lvl, p, q, hp.shape[1]), _padded_basins=lab,
    )


def _contacts(a, b, lvl, nk):
    """Touching basins (labels ``a < b``, sorted) and their pass height, the highest ``lvl``."""
    key = a.astype(np.int64) * (nk + 1) + b
    if key.size == 0:
        return np.empty(0, np.int64), np.empty(0, np.int64), np.empty(0, lvl.dtype)
    top = int(lvl.max()) + 1
    if (nk + 1) ** 2 * top < 2 ** 63:
        # the level in the low digits of one key: a plain sort, much faster
        # than an argsort, puts each contact's highest level last
        full = np.sort(key * top + lvl)
        key = full // top
        last = np.flatnonzero(np.r_[key[1:] != key[:-1], True])
        key = key[last]
        passes = (full[last] - key * top).astype(lvl.dtype)
        return key // (nk + 1), key % (nk + 1), passes
    order = np.argsort(key)  # the order within one key does not matter below
    key_sorted = key[order]
    first = np.flatnonzero(np.r_[True, key_sorted[1:] != key_sorted[:-1]])
    passes = np.maximum.reduceat(lvl[order], first)
    return a[order][first].astype(np.int64), b[order][first].astype(np.int64), passes
