"""Shortest paths: hand-made plans, scipy cross-checks, properties, Moving AI, bad input, CLI."""

import math
from pathlib import Path

import numpy as np
import pytest
from affine import Affine
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from indoortopo import io, synthetic
from indoortopo.cli import main
from indoortopo.errors import ArgumentError, FloorplanError
from indoortopo.topology.pyramid import contraction_pyramid
from indoortopo.routing import (
    Router,
    default_theta,
    profile_csv,
    route_job,
    write_profile_png,
)

MOVINGAI = Path(__file__).resolve().parents[3] / "shared" / "data" / "paths" / "movingai"
SQ2 = math.sqrt(2)


def centre(rc):
    """Map point of a pixel centre on an identity-transform plan."""
    return (rc[1] + 0.5, rc[0] + 0.5)


def box(rows, cols):
    free = np.zeros((rows + 2, cols + 2), dtype=bool)
    free[1:-1, 1:-1] = True
    return free


# --------------------------------------------------------------------------- reference graph


def reference_graph(free, height, pixel, weighting, corner_cutting, blend=0.5):
    """An independent CSR graph of the same weights (one python loop per pixel).

    ``pixel`` = (width, height) of a pixel in map units: a step is ``width`` across,
    ``height`` up or down, and ``hypot(width, height)`` diagonally (1 and sqrt(2) for
    square unit pixels) -- derived here, not read from the router.
    """
    rows, cols = free.shape
    index = -np.ones(free.shape, dtype=np.int64)
    index[free] = np.arange(int(free.sum()))
    steps = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)]
    i_, j_, w_ = [], [], []
    for r, c in zip(*np.nonzero(free)):
        for dr, dc in steps:
            rr, cc = r + dr, c + dc
            if not (0 <= rr < rows and 0 <= cc < cols and free[rr, cc]):
                continue
            if dr and dc and not corner_cutting and not (free[r + dr, c] and free[r, c + dc]):
                continue
            s = height[r, c] + height[rr, cc]
            w = math.hypot(dc * pixel[0], dr * pixel[1])
            if weighting == "height":
                w = w / s
            elif weighting == "blend":
                w = w * ((1 - blend) + 2 * blend / s)
            i_.append(index[r, c])
            j_.append(index[rr, cc])
            w_.append(w)
    n = int(free.sum())
    return csr_matrix((w_, (i_, j_)), shape=(n, n)), index


# --------------------------------------------------------------------------- hand-made plans


def test_straight_corridor_plain_and_height():
    free = box(1, 6)
    for weighting in ("plain", "height"):
        route = Router(free, weighting=weighting).route(centre((1, 1)), centre((1, 6)))
        assert route.pixels.tolist() == [[1, c] for c in range(1, 7)]
        assert route.length == pytest.approx(5.0)
        assert route.heights.tolist() == [1] * 6
    # height: every step joins two pixels of height 1: cost 5 * 1 / 2
    assert Router(free).route(centre((1, 1)), centre((1, 6))).cost == pytest.approx(2.5)


def test_diagonal_and_non_square_pixels():
    free = box(4, 4)
    # pixels 2 map units wide, 1 high (y down): a diagonal step is sqrt(5) long
    t = Affine(2.0, 0.0, 100.0, 0.0, 1.0, 50.0)
    r = Router(free, transform=t, weighting="plain")
    route = r.route((100 + 2 * 1.5, 50 + 1.5), (100 + 2 * 4.5, 50 + 4.5))
    assert route.pixels.tolist() == [[1, 1], [2, 2], [3, 3], [4, 4]]
    assert route.length == pytest.approx(3 * math.sqrt(5))
    assert route.geometry.length == pytest.approx(route.length)
    assert list(route.geometry.coords)[0] == (103.0, 51.5)
    # three steps east along a row: 3 * 2 map units; three steps south: 3 * 1
    assert r.route((103.0, 51.5), (109.0, 51.5)).length == pytest.approx(6.0)
    assert r.route((103.0, 51.5), (103.0, 54.5)).length == pytest.approx(3.0)


def test_corner_cutting_rule():
    # (1,1) -> (2,2) diagonally passes the blocked corner pixel (2,1)
    free = np.zeros((4, 4), dtype=bool)
    free[1, 1] = free[2, 2] = True
    free[1, 2] = True  # only one orthogonal neighbour free
    plain_no = Router(free, weighting="plain").route(centre((1, 1)), centre((2, 2)))
    assert plain_no.pixels.tolist() == [[1, 1], [1, 2], [2, 2]]
    assert plain_no.length == pytest.approx(2.0)
    plain_cut = Router(free, weighting="plain", corner_cutting=True).route(centre((1, 1)), centre((2, 2)))
    assert plain_cut.pixels.tolist() == [[1, 1], [2, 2]]
    assert plain_cut.length == pytest.approx(SQ2)


def test_diagonal_only_contact_is_disconnected_without_corner_cutting():
    free = np.zeros((4, 4), dtype=bool)
    free[1, 1] = free[2, 2] = True
    with pytest.raises(ArgumentError, match="goal .* cannot be reached from start .*corner"):
        Router(free).route(centre((1, 1)), centre((2, 2)))
    route = Router(free, corner_cutting=True).route(centre((1, 1)), centre((2, 2)))
    assert route.pixels.tolist() == [[1, 1], [2, 2]]


def test_height_weighting_keeps_off_the_walls():
    # a 15 x 31 hall; start and goal beside the top wall
    free = box(15, 31)
    a, b = (1, 1), (1, 31)
    plain = Router(free, weighting="plain").route(centre(a), centre(b))
    height = Router(free, weighting="height").route(centre(a), centre(b))
    assert plain.heights.max() == 1  # hugs the wall
    assert height.heights.max() >= 6  # swings out into the open
    assert height.length > plain.length == pytest.approx(30.0)
    blend = Router(free, weighting="blend", blend=0.3).route(centre(a), centre(b))
    assert plain.length <= blend.length <= height.length


def test_waypoints_and_cost_of_legs():
    free = box(10, 10)
    r = Router(free, weighting="height")
    s, v, g = centre((1, 1)), centre((10, 10)), centre((1, 10))
    full = r.route(s, g, via=[v])
    leg1, leg2 = r.route(s, v), r.route(v, g)
    assert full.cost == pytest.approx(leg1.cost + leg2.cost)
    assert full.length == pytest.approx(leg1.length + leg2.length)
    assert full.pixels.tolist() == leg1.pixels.tolist() + leg2.pixels[1:].tolist()
    assert full.waypoint_index.tolist() == [0, leg1.pixels.shape[0] - 1, full.pixels.shape[0] - 1]
    assert full.via == (v,) and full.start == s and full.goal == g


def test_snapping_from_a_wall():
    free = box(3, 5)  # free rows 1..3, cols 1..5
    r = Router(free, weighting="plain", snap_tolerance=1.5)
    route = r.route((0.2, 2.5), (6.8, 2.5))  # in the left wall / the right wall
    assert route.pixels[0].tolist() == [2, 1] and route.pixels[-1].tolist() == [2, 5]
    assert r.snap((3.5, 2.5)) == (2, 3)


def test_reuse_gives_the_same_routes_as_fresh_routers():
    plan = synthetic.office_floor((120, 160), seed=3, pixel_size=0.1, furniture=0.5)
    fp = io.floorplan_from_array(plan.free, pixel_size=0.1)
    shared = Router(fp)
    rng = np.random.default_rng(0)
    rr, cc = np.nonzero(plan.free)
    t = fp.transform
    for _ in range(8):
        i, j = rng.integers(0, rr.size, 2)
        if i == j:
            continue
        a = (t.c + (cc[i] + 0.5) * t.a, t.f + (rr[i] + 0.5) * t.e)
        b = (t.c + (cc[j] + 0.5) * t.a, t.f + (rr[j] + 0.5) * t.e)
        got = shared.route(a, b)
        fresh = Router(fp).route(a, b)
        assert got.cost == fresh.cost
        np.testing.assert_array_equal(got.pixels, fresh.pixels)


@pytest.mark.parametrize("transform, pixel", [
    (Affine.identity(), (1.0, 1.0)),
    (Affine(0.5, 0.0, 10.0, 0.0, -0.3, 20.0), (0.5, 0.3)),  # non-square pixels, y up
])
def test_step_lengths_of_square_and_non_square_pixels(transform, pixel):
    """Plain costs of straight and diagonal runs in an open box: 1 and sqrt(2) per step for
    unit pixels, width / height / hypot(width, height) otherwise."""
    router = Router(box(6, 6), transform=transform, weighting="plain")

    def cost(a, b):
        t = transform
        return router.route((t.c + (a[1] + 0.5) * t.a, t.f + (a[0] + 0.5) * t.e),
                            (t.c + (b[1] + 0.5) * t.a, t.f + (b[0] + 0.5) * t.e)).cost

    w, h = pixel
    assert cost((1, 1), (1, 6)) == pytest.approx(5 * w, rel=1e-12)
    assert cost((1, 1), (6, 1)) == pytest.approx(5 * h, rel=1e-12)
    assert cost((1, 1), (4, 4)) == pytest.approx(3 * math.hypot(w, h), rel=1e-12)
    if pixel == (1.0, 1.0):
        assert cost((1, 1), (4, 4)) == pytest.approx(3 * SQ2, rel=1e-12)


# --------------------------------------------------------------------------- scipy cross-check


@pytest.mark.parametrize("weighting", ["height", "plain", "blend"])
@pytest.mark.parametrize("corner_cutting", [False, True])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_costs_equal_edge_sums_and_scipy_on_random_plans(weighting, corner_cutting, seed):
    rng = np.random.default_rng(seed)
    free = rng.random((24, 31)) > 0.3
    t = Affine(0.5, 0.0, 10.0, 0.0, -0.3, 20.0)  # non-square pixels, y up
    pyr = contraction_pyramid(free)
    router = Router(pyr, transform=t, weighting=weighting, corner_cutting=corner_cutting)
    graph, index = reference_graph(free, pyr.height, (0.5, 0.3), weighting, corner_cutting)
    rr, cc = np.nonzero(free)
    parts = router.parts
    checked = 0
    for i in rng.integers(0, rr.size, 6):
        dist = dijkstra(graph, indices=int(index[rr[i], cc[i]]))
        for j in rng.integers(0, rr.size, 6):
            if i == j or parts[rr[i], cc[i]] != parts[rr[j], cc[j]]:
                continue
            a = (t.c + (cc[i] + 0.5) * t.a, t.f + (rr[i] + 0.5) * t.e)
            b = (t.c + (cc[j] + 0.5) * t.a, t.f + (rr[j] + 0.5) * t.e)
            route = router.route(a, b)
            edges = router.edge_costs(route)
            assert route.cost == pytest.approx(edges.sum(), rel=1e-12)
            assert route.cost == pytest.approx(dist[index[rr[j], cc[j]]], rel=1e-12)
            checked += 1
    assert checked >= 5


# --------------------------------------------------------------------------- properties


@st.composite
def plans(draw):
    """A random plan, a corner-cutting choice and two distinct pixels that are connected.

    Valid by construction (every example reaches the assertions): a whole row is made
    walkable and both ends are drawn from its connected part, found with scipy
    (8-connected with corner cutting, 4-connected without -- a diagonal step without
    corner cutting needs both sides free, so it never joins two 4-components).
    """
    rows = draw(st.integers(3, 14))
    cols = draw(st.integers(3, 14))
    bits = draw(st.lists(st.booleans(), min_size=rows * cols, max_size=rows * cols))
    free = np.array(bits, dtype=bool).reshape(rows, cols)
    row = draw(st.integers(0, rows - 1))
    free[row, :] = True  # at least one connected row
    corner_cutting = draw(st.booleans())
    labels, _ = ndimage.label(free, np.ones((3, 3)) if corner_cutting else None)
    rr, cc = np.nonzero(labels == labels[row, 0])
    i = draw(st.integers(0, rr.size - 1))
    j = draw(st.integers(0, rr.size - 2))
    j += j >= i
    return free, (int(rr[i]), int(cc[i])), (int(rr[j]), int(cc[j])), corner_cutting


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(plans(), st.sampled_from(["height", "plain"]))
def test_route_never_enters_walls_or_cuts_corners(case, weighting):
    free, a, b, corner_cutting = case
    router = Router(free, weighting=weighting, corner_cutting=corner_cutting)
    route = router.route(centre(a), centre(b))
    p = route.pixels
    assert p[0].tolist() == list(a) and p[-1].tolist() == list(b)
    assert free[p[:, 0], p[:, 1]].all()
    d = np.diff(p, axis=0)
    assert (np.abs(d).max(axis=1) == 1).all()
    diag = (d[:, 0] != 0) & (d[:, 1] != 0)
    if not corner_cutting:
        side1 = free[p[:-1, 0] + d[:, 0], p[:-1, 1]]
        side2 = free[p[:-1, 0], p[:-1, 1] + d[:, 1]]
        assert (side1 & side2)[diag].all()
    assert len({tuple(x) for x in p.tolist()}) == len(p)  # simple path
    assert route.cost == pytest.approx(router.edge_costs(route).sum(), rel=1e-12)


# --------------------------------------------------------------------------- Moving AI


def _scenarios(path, every):
    out = []
    with open(path) as fh:
        lines = fh.read().splitlines()[1:]
    for k, line in enumerate(lines):
        f = line.split()
        if len(f) >= 9 and k % every == 0:
            dec = len(f[-1].split(".")[1]) if "." in f[-1] else 0
            out.append((*(int(v) for v in f[-5:-1]), float(f[-1]), dec))
    return out


@pytest.mark.data
@pytest.mark.skipif(not MOVINGAI.is_dir(), reason=f"Moving AI benchmark data absent ({MOVINGAI})")
def test_movingai_sample_lengths():
    maps = sorted(MOVINGAI.glob("*.map"))
    assert maps
    n = 0
    for m in maps:
        router = Router(io.read_floorplan(m), weighting="plain")
        scen = _scenarios(str(m) + ".scen", 300 if "maze" in m.name else 60)
        for sx, sy, gx, gy, opt, dec in scen:
            if (sx, sy) == (gx, gy):
                continue
            length = router.route((sx + 0.5, sy + 0.5), (gx + 0.5, gy + 0.5)).length
            # printed precision: one unit of the last printed decimal (the 5-decimal files
            # were made with a float32 sqrt(2)); 1e-9 relative for the 8-decimal one
            assert abs(length - opt) <= max(10.0 ** -dec, 1e-9 * opt), (m.name, sx, sy, gx, gy)
            n += 1
    assert n > 100


# --------------------------------------------------------------------------- profile, segments


@pytest.fixture(scope="module")
def two_rooms():
    """Two 5 x 5 rooms joined by a one-pixel door at (3, 6); 0.5 m pixels."""
    free = np.zeros((7, 13), bool)
    free[1:6, 1:6] = free[1:6, 7:12] = True
    free[3, 6] = True
    return io.floorplan_from_array(free, pixel_size=0.5)


def test_profile_and_segments_two_rooms(two_rooms, tmp_path):
    res = route_job(two_rooms, (1.0, 1.75), (5.5, 1.75))
    route, prof, seg = res.route, res.profile, res.segments
    assert route.pixels[:, 0].tolist() == [3] * 10
    assert route.length == pytest.approx(4.5)
    assert route.heights.tolist() == [2, 3, 2, 1, 1, 1, 2, 3, 2, 1]
    assert prof.theta == default_theta(res.router.rooms, res.router.pyramid) == 1
    assert prof.height.tolist() == pytest.approx([0.5 * h for h in route.heights])
    assert prof.bottleneck.tolist() == [h <= 1 for h in route.heights]
    assert prof.runs.tolist() == [[3, 5], [9, 9]]
    assert list(seg.kind) == ["room", "door", "room"]
    assert seg.room_id.tolist() == [1, 2, 2] and seg.from_room.tolist() == [1, 1, 2]
    assert seg.door_id.tolist() == [-1, 0, -1]
    assert seg.start.tolist() == [0, 3, 6] and seg.stop.tolist() == [3, 6, 9]
    assert seg.length.sum() == pytest.approx(route.length)
    assert seg.cost.sum() == pytest.approx(route.cost)
    table = res.profile_table
    assert list(table.columns) == ["distance", "height", "height_px", "bottleneck", "x", "y", "row", "col"]
    assert table["distance"].tolist() == pytest.approx([0.5 * i for i in range(10)])
    csv = profile_csv(prof)
    assert csv.splitlines()[0] == "distance,height,height_px,bottleneck"
    assert csv.splitlines()[4] == "1.5,0.5,1,1"
    png = write_profile_png(tmp_path / "p.png", prof)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_segments_by_threshold_components(two_rooms):
    res = route_job(two_rooms, (1.0, 1.75), (5.5, 1.75), tau=1)
    seg = res.segments
    assert seg.by == "tau=1"
    assert res.profile.theta == 1  # bottlenecks are the pixels outside layer tau
    # the last pixel (height 1) is outside layer 1 too, but one pixel at the end is no piece
    assert list(seg.kind) == ["room", "door", "room"]
    assert seg.room_id.tolist() == [1, 2, 2] and seg.from_room.tolist() == [1, 1, 2]
    assert seg.door_id.tolist() == [-1, -1, -1]
    assert seg.length.sum() == pytest.approx(res.route.length)


def test_corridor_kind_on_an_office_floor():
    plan = synthetic.office_floor((300, 400), seed=1)
    r = Router(plan.free)
    rooms = np.flatnonzero(np.array(plan.kinds) == "room") + 1
    # from the first room to the last one: through the corridor
    pts = [np.argwhere(plan.labels == lab).mean(axis=0).round().astype(int) for lab in (rooms[0], rooms[-1])]
    pts = [p if plan.free[tuple(p)] else np.argwhere(plan.labels == lab)[0]
           for p, lab in zip(pts, (rooms[0], rooms[-1]))]
    route = r.route(centre(pts[0]), centre(pts[1]))
    seg = r.segments(route)
    kinds = list(seg.kind)
    assert kinds[0] == kinds[-1] == "room" and "corridor" in kinds and kinds.count("door") >= 2
    # corridor pieces lie (mostly) in the true corridors
    for a, b, k in zip(seg.start, seg.stop, seg.kind):
        truth = plan.labels[route.pixels[a:b + 1, 0], route.pixels[a:b + 1, 1]]
        majority = plan.kinds[np.bincount(truth[truth > 0]).argmax() - 1]
        if k in ("room", "corridor"):
            assert majority == k


def test_layers_to_geopackage_and_shapefile(tmp_path):
    t = Affine(0.05, 0.0, 500000.0, 0.0, -0.05, 5700000.0)
    plan = synthetic.two_rooms_and_door()
    fp = io.floorplan_from_array(plan.free, transform=t, crs="EPSG:25832")
    rows, cols = plan.free.shape
    rr, cc = np.nonzero(plan.free)
    a, b = int(np.argmin(cc)), int(np.argmax(cc))
    pt = lambda i: (t.c + (cc[i] + 0.5) * t.a, t.f + (rr[i] + 0.5) * t.e)  # noqa: E731
    res = route_job(fp, pt(a), pt(b), weighting="plain")
    layers = res.layers
    assert set(layers) == {"route", "segments"}
    route = layers["route"]
    assert route["length"].iloc[0] == pytest.approx(res.route.length)
    assert route["weighting"].iloc[0] == "plain"
    assert (route["start_x"].iloc[0], route["start_y"].iloc[0]) == pt(a)
    assert layers["segments"]["length"].sum() == pytest.approx(res.route.length)
    assert layers["segments"].geometry.length.sum() == pytest.approx(res.route.length)
    for name, gdf in layers.items():
        assert all(len(c) <= 10 for c in gdf.columns), name
    io.write_layers(tmp_path / "r.gpkg", layers)
    io.write_layers(tmp_path / "shp", layers)
    import geopandas as gpd
    back = gpd.read_file(tmp_path / "r.gpkg", layer="segments")
    assert back.crs.to_epsg() == 25832
    assert list(back["kind"]) == list(res.segments.kind)
    assert (tmp_path / "shp" / "route.shp").is_file()


# --------------------------------------------------------------------------- bad input


def test_bad_points_name_which():
    free = box(5, 5)
    free[3, 3] = False
    r = Router(free, snap_tolerance=0.3)
    with pytest.raises(ArgumentError, match=r"start \(-4, 2\) is outside the plan"):
        r.route((-4, 2), centre((2, 2)))
    with pytest.raises(ArgumentError, match=r"goal \(2.5, 99\) is outside the plan"):
        r.route(centre((2, 2)), (2.5, 99))
    with pytest.raises(ArgumentError, match=r"via point 2 \(3.5, 3.5\) is in a wall .*snap_tolerance=0.3"):
        r.route(centre((2, 2)), centre((1, 1)), via=[centre((4, 4)), (3.5, 3.5)])
    with pytest.raises(ArgumentError, match=r"goal must be a pair of numbers"):
        r.route(centre((2, 2)), ("x", 1))
    with pytest.raises(ArgumentError, match=r"start must be finite"):
        r.route((math.nan, 1), centre((2, 2)))
    with pytest.raises(ArgumentError, match="snap to the same pixel"):
        r.route((2.4, 2.4), (2.6, 2.6))


def test_disconnected_goal():
    free = np.zeros((5, 9), bool)
    free[1:4, 1:4] = free[1:4, 5:8] = True
    with pytest.raises(ArgumentError, match=r"goal \(6.5, 2.5\) cannot be reached from start \(1.5, 2.5\)"):
        Router(free).route((1.5, 2.5), (6.5, 2.5))


def test_bad_router_arguments():
    one = np.zeros((3, 3), bool)
    one[1, 1] = True
    with pytest.raises(FloorplanError, match="1 walkable pixel"):
        Router(one)
    free = box(3, 3)
    with pytest.raises(ArgumentError, match="weighting must be one of"):
        Router(free, weighting="fast")
    with pytest.raises(ArgumentError, match=r"blend must be in \[0, 1\]"):
        Router(free, weighting="blend", blend=2)
    with pytest.raises(ArgumentError, match="snap_tolerance must be a finite number"):
        Router(free, snap_tolerance=-1)
    with pytest.raises(ArgumentError, match="theta must be >= 0"):
        Router(free).profile(Router(free).route((1.5, 1.5), (3.5, 3.5)), theta=-1)


# --------------------------------------------------------------------------- command line


@pytest.fixture(scope="module")
def plan_tif(tmp_path_factory):
    plan = synthetic.two_rooms_and_door()
    path = tmp_path_factory.mktemp("route") / "plan.tif"
    io.write_raster(path, plan.free.astype(np.uint8) * 255,
                    transform=Affine(0.1, 0, 1000.0, 0, -0.1, 2000.0), crs="EPSG:25832")
    rr, cc = np.nonzero(plan.free)
    a, b = int(np.argmin(cc)), int(np.argmax(cc))
    pts = [(1000.0 + (cc[i] + 0.5) * 0.1, 2000.0 - (rr[i] + 0.5) * 0.1) for i in (a, b)]
    return path, pts


def test_cli_route_writes_everything(plan_tif, tmp_path, capsys):
    path, (a, b) = plan_tif
    out = tmp_path / "route.gpkg"
    rc = main(["route", str(path), "--from", str(a[0]), str(a[1]), "--to", str(b[0]), str(b[1]),
               "-o", str(out), "--segments", "--profile", str(tmp_path / "p.png"),
               "--table", str(tmp_path / "p.csv"), "-q"])
    assert rc == 0
    assert "segments" in capsys.readouterr().out
    import geopandas as gpd
    route = gpd.read_file(out, layer="route")
    segs = gpd.read_file(out, layer="segments")
    assert route.crs.to_epsg() == 25832
    assert segs["length"].sum() == pytest.approx(route["length"].iloc[0])
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "p.csv").read_text().startswith("distance,height,height_px,bottleneck,x,y")


@pytest.mark.parametrize("extra, message", [
    (["--via"], "--via needs two numbers X Y"),
    (["--via", "1"], "--via needs exactly two numbers"),
    (["--from", "abc", "2"], r"--from: 'abc' is not a number"),
    (["--to", "5", "6"], r"goal \(5, 6\) is outside the plan"),
    (["--from", "1000.05", "1999.95", "--snap-tolerance", "0.01"], "start .* is in a wall"),
])
def test_cli_bad_input_leaves_no_output(plan_tif, tmp_path, capsys, extra, message):
    path, (a, b) = plan_tif
    base = ["route", str(path), "--from", str(a[0]), str(a[1]), "--to", str(b[0]), str(b[1])]
    # later --from/--to override earlier ones
    out = tmp_path / "route.gpkg"
    rc = main(base + extra + ["-o", str(out), "--profile", str(tmp_path / "p.png"), "-q"])
    assert rc == 2
    import re
    assert re.search(message, capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


def test_cli_one_free_pixel(tmp_path, capsys):
    free = np.zeros((5, 5), np.uint8)
    free[2, 2] = 255
    path = tmp_path / "one.tif"
    io.write_raster(path, free, transform=Affine(1, 0, 0, 0, -1, 5), crs="EPSG:25832")
    rc = main(["route", str(path), "--from", "2.5", "2.5", "--to", "2.5", "2.5",
               "-o", str(tmp_path / "r.gpkg"), "-q"])
    assert rc == 2
    assert "1 walkable pixel" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["one.tif"]


# --------------------------------------------------------------------------- one set of rooms


@pytest.fixture(scope="module")
def office_tif(tmp_path_factory):
    """A furnished synthetic office in metres (EPSG:25832), its rooms run (gpkg + labels), two points."""
    from indoortopo.topology.jobs import rooms_job
    from indoortopo.topology import vector

    syn = synthetic.office_floor((300, 400), seed=4, furniture=0.6)
    t = Affine(0.05, 0, 400000.0, 0, -0.05, 5600000.0)
    d = tmp_path_factory.mktemp("office")
    tif = d / "office.tif"
    io.write_raster(tif, syn.free.astype(np.uint8) * 255, transform=t, crs="EPSG:25832")
    plan = io.read_floorplan(tif)
    res = rooms_job(plan)
    gpkg = d / "rooms.gpkg"
    io.write_layers(gpkg, vector.room_layers(res.rooms, transform=t, crs=plan.crs))
    labels = d / "labels.tif"
    io.write_raster(labels, res.rooms.labels.astype("uint32"), transform=t, crs=plan.crs)
    rr, cc = np.nonzero(plan.free)
    far = np.argsort(rr + cc)
    a, b = far[len(far) // 20], far[-len(far) // 20]
    pts = [(400000.0 + 0.05 * (cc[i] + 0.5), 5600000.0 - 0.05 * (rr[i] + 0.5)) for i in (a, b)]
    return plan, res.rooms, gpkg, labels, [(float(x), float(y)) for x, y in pts], tif


def _ids_at(labels, route, seg):
    """Room id under the middle vertex of every non-door segment."""
    mid = (seg.start + seg.stop) // 2
    rc = route.pixels[mid]
    keep = np.array([k != "door" for k in seg.kind])
    return labels[rc[keep, 0], rc[keep, 1]], seg.room_id[keep]


def test_every_command_names_the_rooms_of_the_rooms_layer(office_tif):
    from indoortopo.routing.alternatives import alternatives_job
    from indoortopo.routing.guidance import guidance_job

    plan, rooms, gpkg, labels_tif, (a, b), _ = office_tif
    lab = rooms.labels
    got = {}
    for name, given in (("default", None), ("gpkg", gpkg), ("labels", labels_tif), ("Rooms", rooms)):
        res = route_job(plan, a, b, rooms=given)
        np.testing.assert_array_equal(res.router.rooms.labels, lab)
        want, ids = _ids_at(lab, res.route, res.segments)
        np.testing.assert_array_equal(ids, want)
        got[name] = (res.segments.room_id.tolist(), res.router.default_theta)
    assert len(set(map(str, got.values()))) == 1  # the same segments and theta from every source
    alts = alternatives_job(plan, a, b, k=3, rooms=labels_tif).alternatives
    for alt in alts.routes:
        rc = alt.route.pixels
        seq = lab[rc[:, 0], rc[:, 1]]
        seq = seq[np.r_[True, seq[1:] != seq[:-1]]]
        assert alt.rooms == tuple(int(v) for v in seq if v > 0)
    g = guidance_job(plan, a, b, rooms=gpkg)
    np.testing.assert_array_equal(g.router.rooms.labels, lab)
    for ins in g.guidance.instructions:
        end = g.route.pixels[ins.stop]
        assert ins.room_id == lab[end[0], end[1]]


def test_rooms_default_follows_the_rooms_command_options(office_tif):
    from indoortopo.topology.jobs import rooms_job

    plan, rooms, *_ = office_tif
    plain = rooms_job(plan, openings=False, furniture=False).rooms
    r = Router(plan, room_options={"openings": False, "furniture": False})
    np.testing.assert_array_equal(r.rooms.labels, plain.labels)
    assert not np.array_equal(plain.labels, rooms.labels)  # the options matter on this plan


def test_rooms_that_do_not_fit_the_plan(office_tif, tmp_path):
    plan, rooms, gpkg, labels_tif, (a, b), _ = office_tif
    with pytest.raises(ArgumentError, match=r"rooms labels has 10 x 10 pixels, the plan 300 x 400"):
        Router(plan, rooms=np.ones((10, 10), np.int32))
    holes = rooms.labels.copy()
    holes[plan.free] = 0
    with pytest.raises(ArgumentError, match=r"gives no room to .* walkable pixels .*another plan"):
        Router(plan, rooms=holes)
    shifted = tmp_path / "shifted.tif"
    io.write_raster(shifted, rooms.labels.astype("uint32"),
                    transform=Affine(0.05, 0, 400001.0, 0, -0.05, 5600000.0), crs=plan.crs)
    with pytest.raises(ArgumentError, match=r"is on the grid .*, the plan on"):
        Router(plan, rooms=shifted)
    other = tmp_path / "other.tif"
    io.write_raster(other, rooms.labels.astype("uint32"), transform=plan.transform, crs="EPSG:3035")
    with pytest.raises(ArgumentError, match=r"in the CRS EPSG:3035, the plan in another"):
        Router(plan, rooms=other)
    with pytest.raises(ArgumentError, match="room_options segment the plan"):
        Router(plan, rooms=rooms, room_options={"openings": False})


def test_cli_route_with_rooms_and_labels(office_tif, tmp_path, capsys):
    import geopandas as gpd

    plan, rooms, gpkg, labels_tif, (a, b), tif = office_tif
    base = ["route", str(tif), "--from", repr(a[0]), repr(a[1]), "--to", repr(b[0]), repr(b[1]),
            "--segments", "-q"]
    outs = []
    for extra in ([], ["--rooms", str(gpkg)], ["--labels", str(labels_tif)]):
        out = tmp_path / f"r{len(outs)}.gpkg"
        assert main(base + extra + ["-o", str(out)]) == 0
        outs.append(gpd.read_file(out, layer="segments")["room_id"].tolist())
    assert outs[0] == outs[1] == outs[2]
    out = tmp_path / "bad.gpkg"
    assert main(base + ["--rooms", str(gpkg), "--labels", str(labels_tif), "-o", str(out)]) == 2
    assert "give --rooms or --labels, not both" in capsys.readouterr().err
    assert main(base + ["--labels", str(labels_tif), "--no-openings", "-o", str(out)]) == 2
    assert "with --labels the rooms are already made" in capsys.readouterr().err
    wrong = tmp_path / "wrong.tif"
    io.write_raster(wrong, np.ones((5, 5), np.uint32), transform=plan.transform, crs=plan.crs)
    assert main(base + ["--labels", str(wrong), "-o", str(out)]) == 2
    assert "--labels raster" in capsys.readouterr().err and not out.exists()
