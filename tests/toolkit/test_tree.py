import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from indoortopo.topology.pyramid import contraction_pyramid
from indoortopo.topology.tree import component_tree

import naive


def _compare_with_naive(free):
    tree = component_tree(contraction_pyramid(free))
    ref = naive.tree(free)
    assert tree.n_nodes == len(ref)
    # match nodes by (level, representative pixel): the representative must lie in the node
    ours = {}
    for i in range(tree.n_nodes):
        ours[i] = (int(tree.level[i]), (int(tree.rep[i, 0]), int(tree.rep[i, 1])))
    match = {}
    for j, (level, pixels, _) in enumerate(ref):
        for i, (lv, px) in ours.items():
            if lv == level and px in pixels:
                match[i] = j
    assert len(match) == tree.n_nodes and len(set(match.values())) == len(ref)
    for i, j in match.items():
        level, pixels, parent = ref[j]
        assert tree.area[i] == len(pixels)
        rr = [p[0] for p in pixels]
        cc = [p[1] for p in pixels]
        assert tree.bbox[i].tolist() == [min(rr), min(cc), max(rr) + 1, max(cc) + 1]
        assert tree.peak[i] == max(naive.height(free)[r, c] for r, c in pixels)
        assert (match[tree.parent[i]] if tree.parent[i] >= 0 else -1) == parent
    leaves, maximal = naive.kernels_and_maximal(ref)
    assert sorted(match[k] for k in tree.kernels) == sorted(leaves)
    ref_max = dict(zip(leaves, maximal))
    for k, m in zip(tree.kernels, tree.maximal):
        assert match[m] == ref_max[match[k]]
    # each kernel's maximal component lies inside its own basin
    for j, m in enumerate(tree.maximal):
        pixels = ref[match[m]][1]
        assert {int(tree.basins[r, c]) for r, c in pixels} == {j + 1}
    return tree


def test_two_rooms_and_a_door_by_hand():
    free = np.zeros((7, 13), dtype=bool)
    free[1:6, 1:6] = free[1:6, 7:12] = True
    free[3, 6] = True
    tree = _compare_with_naive(free)
    # layer 0: one component of 51 px; layers 1 and 2: the two room cores; 9 + 1 px
    assert sorted(zip(tree.level.tolist(), tree.area.tolist())) == [
        (0, 51), (1, 9), (1, 9), (2, 1), (2, 1)]
    assert tree.kernel_level().tolist() == [2, 2]
    assert tree.merge_level().tolist() == [1, 1]
    assert tree.edges.tolist() == [[1, 2, 1]]


def test_nested_split_three_rooms():
    free = np.zeros((9, 25), dtype=bool)
    free[1:8, 1:8] = free[1:8, 9:16] = free[1:8, 17:24] = True
    free[3:6, 8] = True   # wide door between rooms 1 and 2
    free[4, 16] = True    # narrow door between rooms 2 and 3
    tree = _compare_with_naive(free)
    assert tree.n_kernels == 3
    assert len(tree.roots) == 1


@settings(max_examples=80, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 12), st.integers(1, 12)), elements=st.booleans()))
def test_tree_equals_naive_layer_by_layer_tree(free):
    assume(free.any())
    _compare_with_naive(free)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_tree_on_blocky_random_plans(seed):
    rng = np.random.default_rng(seed)
    free = np.kron(rng.random((5, 6)) < 0.7, np.ones((3, 3), bool))
    assume(free.any())
    _compare_with_naive(free)


def test_children_and_exports():
    free = np.zeros((7, 13), dtype=bool)
    free[1:6, 1:6] = free[1:6, 7:12] = True
    free[3, 6] = True
    tree = component_tree(contraction_pyramid(free))
    root = int(tree.roots[0])
    assert sorted(tree.level[tree.children(root)].tolist()) == [1, 1]
    d = json.loads(tree.to_json())
    assert len(d["nodes"]) == tree.n_nodes and len(d["edges"]) == tree.n_nodes - 1
    assert sum(n["kernel"] for n in d["nodes"]) == 2
    g = ET.fromstring(tree.to_graphml())
    ns = {"g": "http://graphml.graphdrawing.org/xmlns"}
    assert len(g.findall(".//g:node", ns)) == tree.n_nodes
    assert len(g.findall(".//g:edge", ns)) == tree.n_nodes - 1


def test_rejects_non_pyramid():
    with pytest.raises(TypeError, match="Pyramid"):
        component_tree(np.ones((3, 3), bool))
