"""Alternative routes: corridor loops, selection rules, measures, layers, bad input, CLI."""

import math

import numpy as np
import pytest
from affine import Affine
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from indoortopo import io, synthetic
from indoortopo.routing.alternatives import (
    DISTINCT,
    METHODS,
    alternatives,
    alternatives_job,
    alternatives_layer,
    parse_distinct,
)
from indoortopo.cli import main
from indoortopo.errors import ArgumentError
from indoortopo.routing import Router

# corridor_loop(room=(30, 20), corridor=6, length=40, wall=2): rows 2..31 are the rooms'
# interiors, columns 2..21 the left room, 66..85 the right room; the top corridor is rows
# 2..7 and the bottom one rows 26..31, columns 24..63.
START, GOAL = (12.5, 17.5), (75.5, 17.5)
TOP, BOTTOM = range(2, 8), range(26, 32)


@pytest.fixture(scope="module")
def loop2():
    return Router(synthetic.corridor_loop(n_corridors=2, door=2).free)


@pytest.fixture(scope="module")
def loop1():
    return Router(synthetic.corridor_loop(n_corridors=1, door=2).free)


def corridor_of(route):
    """'top' or 'bottom': the corridor rows the route uses at the block's middle column."""
    rows = route.pixels[route.pixels[:, 1] == 44, 0]
    assert rows.size >= 1
    if all(r in TOP for r in rows):
        return "top"
    assert all(r in BOTTOM for r in rows)
    return "bottom"


def assert_walkable(router, route):
    free = router.pyramid.free
    rc = route.pixels
    assert free[rc[:, 0], rc[:, 1]].all()
    d = np.diff(rc, axis=0)
    assert np.abs(d).max() == 1 and (np.abs(d).sum(axis=1) > 0).all()
    diag = np.flatnonzero(np.abs(d).sum(axis=1) == 2)
    # no corner cutting: both orthogonal neighbours of a diagonal step are free
    assert free[rc[diag, 0] + d[diag, 0], rc[diag, 1]].all()
    assert free[rc[diag, 0], rc[diag, 1] + d[diag, 1]].all()


@pytest.mark.parametrize("method", METHODS)
def test_two_corridors_give_exactly_two_alternatives(loop2, method):
    alts = alternatives(loop2, START, GOAL, k=3, method=method)
    assert alts.count == 2
    assert sorted(corridor_of(a.route) for a in alts.routes) == ["bottom", "top"]
    assert [a.rank for a in alts.routes] == [1, 2]
    # each route crosses left room -> its corridor -> right room, in that order
    lab = loop2.rooms.labels
    left, right = lab[int(START[1]), int(START[0])], lab[int(GOAL[1]), int(GOAL[0])]
    top, bottom = lab[4, 44], lab[28, 44]
    assert len({left, right, top, bottom}) == 4
    assert {corridor_of(a.route): a.rooms for a in alts.routes} == {
        "top": (left, top, right), "bottom": (left, bottom, right)}
    for a in alts.routes:
        assert_walkable(loop2, a.route)
        assert a.route.geometry.length == pytest.approx(a.route.length)


@pytest.mark.parametrize("method", METHODS)
def test_one_corridor_gives_one(loop1, method):
    alts = alternatives(loop1, START, GOAL, k=3, method=method)
    assert alts.count == 1
    assert corridor_of(alts.routes[0].route) == "top"


@pytest.mark.parametrize("method", METHODS)
def test_first_route_is_the_shortest_path(loop2, method):
    direct = loop2.route(START, GOAL)
    alts = alternatives(loop2, START, GOAL, k=2, method=method)
    first = alts.routes[0]
    assert first.route.cost == pytest.approx(direct.cost, rel=1e-12)
    assert first.route.length == pytest.approx(direct.length, rel=1e-12)
    assert (first.stretch, first.len_ratio, first.sharing) == (1.0, 1.0, 1.0)
    assert alts.shortest is first.route
    # later routes cost at least as much (the optimal one is optimal)
    assert all(a.route.cost >= first.route.cost * (1 - 1e-12) for a in alts.routes)


@pytest.mark.parametrize("distinct", ["rooms", "components", "sequence", "jaccard:0.5",
                                      "components:1", "sequence:2"])
def test_every_selection_rule_separates_the_corridors(loop2, distinct):
    alts = alternatives(loop2, START, GOAL, k=3, distinct=distinct)
    assert alts.count == 2
    assert alts.distinct == distinct.split(":")[0]
    if distinct == "components:1":
        assert alts.tau == 1


def test_jaccard_threshold(loop2):
    # the two corridor routes cross components {1, 3, 2} and {1, 4, 2} at tau = 1: J = 2/4
    a = alternatives(loop2, START, GOAL, k=3, distinct="jaccard", jaccard=0.5, tau=1)
    sets = [set(x.components) for x in a.routes]
    assert a.count == 2 and len(sets[0] & sets[1]) / len(sets[0] | sets[1]) == 0.5
    b = alternatives(loop2, START, GOAL, k=3, distinct="jaccard", jaccard=0.4, tau=1)
    assert b.count == 1


def test_measures(loop2):
    alts = alternatives(loop2, START, GOAL, k=3, method="plateau-height")
    one, two = alts.routes
    assert two.len_ratio == pytest.approx(two.route.length / one.route.length)
    assert two.stretch == pytest.approx(two.route.cost / one.route.cost) and two.stretch >= 1
    # the routes leave the start room in opposite directions: nothing shared
    assert two.sharing == 0.0 and one.max_sharing == two.max_sharing == 0.0
    np.testing.assert_array_equal(alts.sharing, np.eye(2))
    assert 0 < two.local_opt <= 1 and one.local_opt == 1.0
    assert alts.searches == 3 and alts.iterations == 1 and alts.candidates >= 1
    assert alts.searches_per_route == 3.0
    assert alts.checks >= 1 and alts.settled > 0


def _steps(route):
    """{frozenset of two pixels: step length} of a route."""
    rc = [tuple(p) for p in route.pixels.tolist()]
    return {frozenset((p, q)): math.hypot(p[0] - q[0], p[1] - q[1]) for p, q in zip(rc, rc[1:])}


def test_island_shortest_and_sharing():
    # a 3-wide hall with a one-pixel island, entered and left by 1-wide passages (rows 2)
    free = np.zeros((5, 17), bool)
    free[1:4, 4:13] = True
    free[2, 1:16] = True
    free[2, 8] = False
    r = Router(free, weighting="plain")
    start, goal = (1.5, 2.5), (15.5, 2.5)
    # at tau = 0 the free space is one component: no second route is different
    one = alternatives(r, start, goal, k=2, distinct="sequence:0", method="penalty")
    assert one.count == 1
    # 10 orthogonal steps and 2 diagonals round the island (no corner cutting)
    assert one.routes[0].route.length == pytest.approx(12 + 2 * math.sqrt(2))
    # with jaccard:1 every other candidate is "different"; sharing is measured, not filtered:
    # the two ways round the island share the 3 steps of each passage
    for method in METHODS:
        two = alternatives(r, start, goal, k=2, distinct="jaccard:1", method=method,
                           max_sharing=None, max_stretch=None)
        assert two.count == 2, method
        s0, s1 = _steps(two.routes[0].route), _steps(two.routes[1].route)
        assert s0 != s1  # never the same route twice
        shared = sum(v for key, v in s1.items() if key in s0)
        assert two.routes[1].sharing == pytest.approx(shared / two.routes[1].length)
        assert two.sharing[0, 1] == pytest.approx(shared / two.routes[0].length)
    # band=0: the classic penalty of the route's own pixels
    pen = alternatives(r, start, goal, k=2, distinct="jaccard:1", method="penalty",
                       max_sharing=None, max_stretch=None, band=0.0)
    assert pen.band == 0
    assert pen.routes[1].sharing == pytest.approx(6 / (12 + 2 * math.sqrt(2)))
    # the default max_sharing (0.8) keeps it, 0.4 drops it
    assert alternatives(r, start, goal, k=2, distinct="jaccard:1", method="penalty",
                        max_sharing=0.4, max_stretch=None, band=0.0).count == 1


def test_filters(loop2):
    # the limit applies to the stretch, the cost ratio
    s2 = alternatives(loop2, START, GOAL, k=3, method="penalty-topology", max_stretch=None).routes[1].stretch
    assert s2 > 1.0
    assert alternatives(loop2, START, GOAL, k=3, method="penalty-topology",
                        max_stretch=(1 + s2) / 2).count == 1
    assert alternatives(loop2, START, GOAL, k=3, method="penalty-topology",
                        max_stretch=s2 * (1 + 1e-6)).count == 2
    assert alternatives(loop2, START, GOAL, k=3, max_stretch=None, max_sharing=None).count == 2
    strict = alternatives(loop2, START, GOAL, k=3, method="plateau-height", min_local_opt=1.0)
    assert all(a.local_opt == 1.0 for a in strict.routes)


def test_k_one_and_repeat_queries_leave_no_state(loop2):
    one = alternatives(loop2, START, GOAL, k=1)
    assert one.count == 1
    results = [alternatives(loop2, START, GOAL, k=3, method=m) for m in METHODS for _ in range(2)]
    for a, b in zip(results[::2], results[1::2]):
        assert [x.route.cost for x in a.routes] == [x.route.cost for x in b.routes]
    direct = loop2.route(START, GOAL)
    assert direct.cost == pytest.approx(one.routes[0].route.cost)


def test_penalty_topology_needs_fewer_iterations(loop2):
    plain = alternatives(loop2, START, GOAL, k=2, method="penalty")
    topo = alternatives(loop2, START, GOAL, k=2, method="penalty-topology")
    assert plain.count == topo.count == 2
    assert topo.iterations <= plain.iterations


def test_layer_and_job(tmp_path):
    free = synthetic.corridor_loop(n_corridors=2, door=2).free
    t = Affine(0.05, 0, 500000.0, 0, -0.05, 5700000.0)
    plan = io.floorplan_from_array(free, transform=t, crs="EPSG:25832")
    start = (500000.0 + 12.5 * 0.05, 5700000.0 - 17.5 * 0.05)
    goal = (500000.0 + 75.5 * 0.05, 5700000.0 - 17.5 * 0.05)
    res = alternatives_job(plan, start, goal, k=3, method="plateau-height")
    layer = res.layers["alternatives"]
    assert list(layer["rank"]) == [1, 2]
    assert layer.crs.to_epsg() == 25832
    assert set(layer.columns) >= {"rank", "length", "stretch", "len_ratio", "sharing", "max_share",
                                  "method", "components", "rooms", "h_sig", "local_opt", "geometry"}
    assert all(len(c) <= 10 for c in layer.columns)
    np.testing.assert_allclose(layer.geometry.length, layer["length"])
    assert layer["length"].iloc[0] == pytest.approx(res.alternatives.routes[0].length)
    assert res.alternatives.routes[0].route.length == pytest.approx(
        Router(plan).route(start, goal).length)
    written = io.write_layers(tmp_path / "alt.shp", res.layers)
    import geopandas as gpd
    back = gpd.read_file(written[0])
    assert len(back) == 2 and back.crs.to_epsg() == 25832
    again = alternatives_layer(res.alternatives, transform=plan.transform, crs=plan.crs)
    assert list(again["method"]) == ["plateau-height"] * 2


def test_parse_distinct():
    assert parse_distinct("components:3") == ("components", 3)
    assert parse_distinct(" Rooms ") == ("rooms", None)
    assert parse_distinct("jaccard:0.25") == ("jaccard", 0.25)
    assert parse_distinct("sequence") == ("sequence", None)
    assert parse_distinct("rooms+homotopy") == ("rooms+homotopy", None)
    assert set(DISTINCT) == {"rooms+homotopy", "homotopy", "rooms", "components", "sequence", "jaccard"}


@pytest.mark.parametrize("kwargs, message", [
    (dict(k=0), "k must be an integer >= 1"),
    (dict(method="dijkstra"), "method must be one of"),
    (dict(distinct="doors"), "distinct must be one of"),
    (dict(distinct="jaccard"), None),
    (dict(distinct="jaccard:2"), r"must be in \[0, 1\]"),
    (dict(distinct="components:x"), "is not a layer number"),
    (dict(distinct="rooms:3"), "takes no value"),
    (dict(max_stretch=0.5), r"max_stretch must be a number in \[1, inf\]"),
    (dict(max_sharing=1.5), r"max_sharing must be a number in \[0, 1\]"),
    (dict(penalty=1.0), "penalty must be > 1"),
    (dict(tau=-1), "tau must be >= 0"),
    (dict(bound=0.9), r"bound must be a number in \[1, inf\]"),
])
def test_bad_arguments(loop2, kwargs, message):
    if message is None:  # 'jaccard' alone uses the jaccard keyword (default 0.5)
        assert alternatives(loop2, START, GOAL, **kwargs).count == 2
        return
    with pytest.raises(ArgumentError, match=message):
        alternatives(loop2, START, GOAL, **kwargs)


def test_bad_points(loop2):
    with pytest.raises(ArgumentError, match=r"goal .* is outside the plan"):
        alternatives(loop2, START, (500.0, 5.0))
    with pytest.raises(ArgumentError, match="snap to the same pixel"):
        alternatives(loop2, START, START)
    with pytest.raises(ArgumentError, match="router must be an indoortopo.routing.Router"):
        alternatives(np.ones((3, 3), bool), START, GOAL)
    free = np.zeros((5, 9), bool)
    free[1:4, 1:4] = free[1:4, 5:8] = True
    with pytest.raises(ArgumentError, match="cannot be reached from start"):
        alternatives(Router(free), (1.5, 1.5), (7.5, 1.5))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), method=st.sampled_from(METHODS))
def test_random_plans_give_valid_distinct_routes(seed, method):
    rng = np.random.default_rng(seed)
    free = np.ones((24, 30), bool)
    free[[0, -1], :] = free[:, [0, -1]] = False
    for _ in range(5):  # a few blocks make loops
        r, c = rng.integers(3, 18), rng.integers(3, 24)
        free[r:r + rng.integers(2, 6), c:c + rng.integers(2, 6)] = False
    router = Router(free)
    # two distinct pixels of the largest 4-connected part (no corner cutting): always valid
    labels, _ = ndimage.label(free)
    rr, cc = np.nonzero(labels == 1 + np.argmax(np.bincount(labels.ravel())[1:]))
    i, j = rng.choice(rr.size, size=2, replace=False)
    a, b = (cc[i] + 0.5, rr[i] + 0.5), (cc[j] + 0.5, rr[j] + 0.5)
    alts = alternatives(router, a, b, k=3, method=method, distinct="sequence:1", max_stretch=2.0)
    assert alts.routes[0].route.cost == pytest.approx(router.route(a, b).cost, rel=1e-9)
    keys = [a_.components for a_ in alts.routes]
    assert len(set(keys)) == len(keys)
    for x in alts.routes:
        assert_walkable(router, x.route)
        assert tuple(x.route.pixels[0]) == (rr[i], cc[i]) and tuple(x.route.pixels[-1]) == (rr[j], cc[j])
        assert x.stretch <= 2.0 * (1 + 1e-9)
        assert 0 < x.local_opt <= 1


# ---------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def loop_tif(tmp_path_factory):
    free = synthetic.corridor_loop(n_corridors=2, door=2).free
    path = tmp_path_factory.mktemp("alt") / "loop.tif"
    io.write_raster(path, free.astype(np.uint8) * 255,
                    transform=Affine(0.1, 0, 1000.0, 0, -0.1, 2000.0), crs="EPSG:25832")
    pts = [(1000.0 + x * 0.1, 2000.0 - y * 0.1) for x, y in (START, GOAL)]
    return path, pts


def _args(loop_tif):
    path, (a, b) = loop_tif
    return ["route", str(path), "--from", repr(a[0]), repr(a[1]), "--to", repr(b[0]), repr(b[1])]


@pytest.mark.parametrize("method", ["penalty-topology", "plateau-height"])
def test_cli_alternatives(loop_tif, tmp_path, capsys, method):
    out = tmp_path / "alt.gpkg"
    rc = main(_args(loop_tif) + ["--alternatives", "3", "--method", method, "--distinct", "rooms",
                                 "--max-stretch", "1.3", "-o", str(out), "-q"])
    assert rc == 0
    assert "2 of 3 routes" in capsys.readouterr().out
    import geopandas as gpd
    layer = gpd.read_file(out, layer="alternatives")
    assert list(layer["rank"]) == [1, 2] and set(layer["method"]) == {method}
    assert layer.crs.to_epsg() == 25832
    assert (layer["stretch"] <= 1.3).all()


def test_cli_distinct_components_and_tau(loop_tif, tmp_path, capsys):
    out = tmp_path / "alt.gpkg"
    assert main(_args(loop_tif) + ["--alternatives", "2", "--distinct", "components:1",
                                   "-o", str(out), "-q"]) == 0
    import geopandas as gpd
    assert list(gpd.read_file(out, layer="alternatives")["tau"]) == [1, 1]


@pytest.mark.parametrize("extra, message", [
    (["--alternatives", "0"], "--alternatives must be at least 1"),
    (["--alternatives", "2", "--segments"], "--segments is not available with --alternatives"),
    (["--alternatives", "2", "--distinct", "walls"], "distinct must be one of"),
    (["--alternatives", "2", "--distinct", "components:2", "--tau", "3"], "contradicts"),
    (["--alternatives", "2", "--max-stretch", "0.5"], "max_stretch must be"),
])
def test_cli_alternatives_bad_input(loop_tif, tmp_path, capsys, extra, message):
    out = tmp_path / "alt.gpkg"
    rc = main(_args(loop_tif) + extra + ["-o", str(out), "-q"])
    assert rc == 2
    import re
    assert re.search(message, capsys.readouterr().err)
    assert not out.exists()


@pytest.mark.parametrize("method", METHODS)
def test_cancel_leaves_the_router_clean(loop2, method):
    from indoortopo.errors import CancelledError

    calls = []

    def stop(fraction, message):
        calls.append(message)
        return len(calls) < 3

    with pytest.raises(CancelledError):
        alternatives(loop2, START, GOAL, k=3, method=method, progress=stop)
    again = alternatives(loop2, START, GOAL, k=3, method=method)
    assert again.count == 2
    assert again.routes[0].route.cost == pytest.approx(loop2.route(START, GOAL).cost)


@pytest.mark.parametrize("method", METHODS)
def test_local_optimality_filter_inside_the_search(method):
    # the T-test runs during the selection while the search trees are held: with a filter
    # that passes everything the result must equal the unfiltered one
    plan = synthetic.corridor_loop(n_corridors=2, door=2)
    router = Router(plan.free)
    ref = alternatives(router, START, GOAL, k=3, method=method, max_stretch=None)
    got = alternatives(router, START, GOAL, k=3, method=method, max_stretch=None, min_local_opt=0.0)
    assert [a.route.pixels.tolist() for a in got.routes] == [a.route.pixels.tolist() for a in ref.routes]
    assert [a.local_opt for a in got.routes] == [a.local_opt for a in ref.routes]
    again = alternatives(router, START, GOAL, k=3, method=method, max_stretch=None)
    assert [a.route.cost for a in again.routes] == [a.route.cost for a in ref.routes]


# ---------------------------------------------------------------------------
# Homotopy: routes on different sides of a real obstacle are different
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def open_loop2():
    """Two corridors around a block, open at their mouths (no doors): not rooms of their own."""
    return Router(synthetic.corridor_loop(n_corridors=2).free)


@pytest.mark.parametrize("method", METHODS)
def test_open_corridors_give_two_routes_with_every_method(open_loop2, method):
    alts = alternatives(open_loop2, START, GOAL, k=3, method=method)
    assert [corridor_of(a.route) for a in alts.routes] in (["top", "bottom"], ["bottom", "top"])
    assert alts.obstacles == 1
    assert sorted(a.h_signature for a in alts.routes) == [(0,), (1,)]  # the ray goes up: the top route crosses it
    for a in alts.routes:
        assert a.h_signature == ((1,) if corridor_of(a.route) == "top" else (0,))
    # ranked by cost; stretch is the cost ratio (>= 1), len_ratio the length ratio
    assert alts.routes[1].stretch >= 1.0 and alts.routes[0].stretch == 1.0
    assert alts.routes[1].route.cost >= alts.routes[0].route.cost


@pytest.mark.parametrize("method", METHODS)
def test_open_single_corridor_gives_one(method):
    r = Router(synthetic.corridor_loop(n_corridors=1).free)
    alts = alternatives(r, START, GOAL, k=3, method=method)
    assert alts.count == 1 and alts.obstacles == 0


def _pillared_hall():
    free = np.zeros((42, 82), bool)
    free[1:-1, 1:-1] = True
    for r in range(8, 36, 9):
        for c in range(10, 75, 10):
            free[r:r + 2, c:c + 2] = False  # 2 x 2 pillars, 4 px: below (4 * theta)^2
    return free


@pytest.mark.parametrize("method", METHODS)
def test_pillars_do_not_make_routes_different(method):
    r = Router(_pillared_hall())
    alts = alternatives(r, (3.5, 20.5), (78.5, 20.5), k=3, method=method)
    assert alts.count == 1 and alts.obstacles == 0
    # counted as obstacles (min_obstacle 1 px^2) the pillars give routes past different sides
    many = alternatives(r, (3.5, 20.5), (78.5, 20.5), k=3, method=method, min_obstacle=1.0)
    assert many.obstacles == 28
    assert len({a.h_signature for a in many.routes}) == many.count


def test_h_signature_by_hand():
    from indoortopo.routing.alternatives import h_signature

    rays = np.array([[2, 3], [2, 6]])
    over = np.array([[3, 1], [2, 1], [1, 2], [1, 3], [1, 4], [1, 5], [1, 6], [1, 7], [2, 8]])
    assert h_signature(over, rays).tolist() == [1, 1]
    back = over[::-1]
    assert h_signature(back, rays).tolist() == [-1, -1]
    between = np.array([[3, 1], [2, 1], [1, 2], [1, 3], [1, 4], [2, 5], [3, 5], [4, 5], [5, 6], [5, 7]])
    assert h_signature(between, rays).tolist() == [1, 0]
    assert h_signature(between[:1], rays).tolist() == [0, 0]


def _block_grid(n=3, block=6, corridor=3):
    side = n * block + (n + 1) * corridor
    free = np.zeros((side + 2, side + 2), bool)
    free[1:-1, 1:-1] = True
    for i in range(n):
        for j in range(n):
            r0 = 1 + corridor + i * (block + corridor)
            c0 = 1 + corridor + j * (block + corridor)
            free[r0:r0 + block, c0:c0 + block] = False
    return free


def _classes_within(router, a, b, bound, rays):
    """Reference: Dijkstra over (pixel, H-signature) states, pruned with the exact distance to b."""
    import heapq

    from indoortopo.routing.alternatives import h_signature

    free, h = router.pyramid.free, router.pyramid.height
    rows, cols = free.shape
    steps = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)]

    def nbrs(p):
        r, c = p
        for k, (dr, dc) in enumerate(steps):
            rr, cc = r + dr, c + dc
            if 0 <= rr < rows and 0 <= cc < cols and free[rr, cc] and \
                    not (dr and dc and not (free[r + dr, c] and free[r, c + dc])):
                yield router.weights[k, h[p] + h[rr, cc]], (rr, cc)

    dist, heap = {b: 0.0}, [(0.0, b)]
    while heap:
        d, p = heapq.heappop(heap)
        if d <= dist[p]:
            for w, q in nbrs(p):
                if d + w < dist.get(q, math.inf):
                    dist[q] = d + w
                    heapq.heappush(heap, (d + w, q))
    limit = bound * dist[a] * (1 + 1e-9)
    zero = (0,) * rays.shape[0]
    best, heap, found = {(a, zero): 0.0}, [(0.0, a, zero)], {}
    while heap:
        d, p, sig = heapq.heappop(heap)
        if d > best[(p, sig)]:
            continue
        if p == b:
            found.setdefault(sig, d / dist[a])
            continue
        for w, q in nbrs(p):
            if d + w + dist[q] <= limit:
                ns = tuple(int(x + y) for x, y in zip(sig, h_signature(np.array([p, q]), rays)))
                if d + w < best.get((q, ns), math.inf):
                    best[(q, ns)] = d + w
                    heapq.heappush(heap, (d + w, q, ns))
    return found


@pytest.mark.parametrize("method", METHODS)
def test_block_grid_gives_the_homotopy_classes_within_the_bound(method):
    from indoortopo.routing.alternatives import _workspace

    free = _block_grid()
    r = Router(free)
    mid, side = 16, free.shape[0]
    a, b = (2.5, mid + 0.5), (side - 2.5, mid + 0.5)
    rays, _ = _workspace(r).obstacles((4 * r.default_theta) ** 2)
    assert rays.shape[0] == 9
    for bound in (1.1, 1.25, 1.5):
        ref = _classes_within(r, (mid, 2), (mid, side - 3), bound, rays)
        alts = alternatives(r, a, b, k=30, method=method, max_stretch=bound, bound=bound,
                            max_sharing=None, max_iterations=60, patience=20)
        got = {x.h_signature: x.stretch for x in alts.routes}
        assert len(got) == alts.count  # one route per class
        assert set(got) <= set(ref)    # every route is one of the classes within the bound ...
        for sig, stretch in got.items():  # ... and no cheaper than the best route of its class
            assert stretch >= ref[sig] * (1 - 1e-9)
        if bound < 1.5:                # all of them while the bound is tight (2 classes)
            assert len(ref) == 2 and set(got) == set(ref)
        else:                          # 12 classes: the methods find a part (2, 2, 5, 5)
            assert len(ref) == 12 and 2 <= alts.count <= 12


def test_penalty_band_moves_the_next_search_off_the_route():
    # one wide corridor, no obstacle: the second penalised search must leave the first
    # route's band (not run one pixel beside it)
    from indoortopo.routing.alternatives import _workspace

    free = box_free = np.zeros((22, 62), bool)
    box_free[1:-1, 1:-1] = True
    r = Router(free)
    alts = alternatives(r, (2.5, 10.5), (59.5, 10.5), k=2, method="penalty", distinct="jaccard:1",
                        max_sharing=None, max_stretch=None, band=8.0, max_iterations=2, patience=1,
                        penalty=4.0)
    assert alts.band == 4 and alts.searches == 2 and alts.count == 2
    one, two = (x.route.pixels for x in alts.routes)
    mid1 = one[np.abs(one[:, 1] - 30) == 0, 0]
    mid2 = two[np.abs(two[:, 1] - 30) == 0, 0]
    assert np.abs(mid2[:, None] - mid1[None, :]).min() > 4  # outside the band at the middle
    assert (_workspace(r).pm == 1.0).all()  # the penalties are undone
