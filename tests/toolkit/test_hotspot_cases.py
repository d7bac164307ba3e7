"""Hot spots an analyst expects to find, on a generated office floor (issue 19, part 1).

The floor is :func:`indoortopo.synthetic.office_floor`'s ground truth (88 rooms
and 7 corridors, the doors it cut), so the room graph is known exactly.  The
Gi* z-scores, normal p-values and FDR classes are also recomputed here from
the textbook formulas (Ord & Getis 1995; Benjamini & Hochberg 1995) without
esda.
"""

import math
import re
import warnings

import geopandas as gpd
import numpy as np
import pandas as pd
import pytest
from affine import Affine
from hypothesis import given, settings
from hypothesis import strategies as st
from rasterio import features
from shapely.geometry import LineString, Point, box, shape
from shapely.ops import unary_union

from indoortopo import cli, io, stats, synthetic
from indoortopo.stats import report
from indoortopo.errors import ArgumentError

CRS = "EPSG:25832"


@pytest.fixture(scope="module")
def floor():
    plan = synthetic.office_floor((440, 540), seed=0, pixel_size=0.1, room_size=(3.0, 6.0))
    assert plan.n_rooms == 88
    t = Affine(0.1, 0, 413000.0, 0, -0.1, 5318000.0)
    labels = np.asarray(plan.labels, dtype=np.int32)
    parts = {}
    for geom, v in features.shapes(labels, mask=labels > 0, transform=t):
        parts.setdefault(int(v), []).append(shape(geom))
    ids = sorted(parts)
    rooms = gpd.GeoDataFrame({"room_id": ids, "kind": [plan.kinds[i - 1] for i in ids]},
                             geometry=[unary_union(parts[i]) for i in ids], crs=CRS)
    dl = np.asarray(plan.door_labels)
    centre = dict(zip(ids, rooms.geometry.representative_point()))
    adjacency = gpd.GeoDataFrame(
        {"room_a": dl[:, 0], "room_b": dl[:, 1]},
        geometry=[LineString([centre[a], centre[b]]) for a, b in dl], crs=CRS)
    nb = {i: set() for i in ids}
    for a, b in zip(adjacency.room_a, adjacency.room_b):
        nb[int(a)].add(int(b))
        nb[int(b)].add(int(a))
    return {"rooms": rooms, "adjacency": adjacency}, nb


def naive_neighbourhoods(nb, xy, k):
    """The neighbourhoods of min_neighbours=k, written another way than stats does.

    Hop counts from every room by breadth-first search over the whole graph; a
    room with 1..k-1 door neighbours takes the other rooms of its component
    sorted by (doors away, centroid distance) up to the k-th, and every room
    of the k-th one's order at no greater distance.
    """
    out = {}
    for i in nb:
        if not nb[i] or len(nb[i]) >= k:
            out[i] = set(nb[i])
            continue
        hops, todo = {i: 0}, [i]
        for r in todo:
            for j in nb[r]:
                if j not in hops:
                    hops[j] = hops[r] + 1
                    todo.append(j)
        key = {j: (h, math.dist(xy[i], xy[j])) for j, h in hops.items() if j != i}
        ranked = sorted(key, key=key.get)
        if len(ranked) <= k:
            out[i] = set(ranked)
            continue
        h, d = key[ranked[k - 1]]
        out[i] = {j for j in ranked if key[j][0] < h or (key[j][0] == h and key[j][1] <= d)}
    return out


def centroids(rooms):
    return {int(r): (g.centroid.x, g.centroid.y) for r, g in zip(rooms.room_id, rooms.geometry)}


def events(rooms, per_room, seed=0):
    rng = np.random.default_rng(seed)
    pts = []
    for rid, g in zip(rooms["room_id"], rooms.geometry):
        x0, y0, x1, y1 = g.bounds
        k = per_room[int(rid)]
        while k:
            p = Point(rng.uniform(x0, x1), rng.uniform(y0, y1))
            if g.contains(p):
                pts.append(p)
                k -= 1
    return gpd.GeoDataFrame(geometry=pts, crs=rooms.crs)


def textbook_gi(y, nb, order):
    """Gi* z (Ord & Getis 1995, eq. 14, binary weights, w_ii = 1) and two-sided normal p."""
    y = np.asarray(y, float)
    n = len(y)
    xbar = y.mean()
    s = math.sqrt((y ** 2).mean() - xbar ** 2)
    pos = {r: k for k, r in enumerate(order)}
    z = np.empty(n)
    for k, r in enumerate(order):
        members = [k] + [pos[j] for j in nb[r]]
        wi = len(members)  # W_i = S_1i for binary weights
        z[k] = (y[members].sum() - xbar * wi) / (s * math.sqrt((n * wi - wi ** 2) / (n - 1)))
    p = np.array([math.erfc(abs(v) / math.sqrt(2)) for v in z])
    return z, p


def textbook_bins(z, p, fdr):
    """Gi_Bin by hand: for each level, BH keeps the k smallest p with p_(k) <= level k / m."""
    bins = np.zeros(len(z), int)
    order = np.argsort(p)
    m = len(p)
    for level, a in ((1, 0.10), (2, 0.05), (3, 0.01)):
        if fdr:
            passed = [k for k in range(m) if p[order[k]] <= a * (k + 1) / m]
            sig = np.zeros(m, bool)
            if passed:
                sig[order[:passed[-1] + 1]] = True
        else:
            sig = p <= a
        bins[sig] = level * np.sign(z[sig])
    return bins


@pytest.fixture(scope="module")
def one_hot(floor):
    """285 events in one room, 85 in each of its neighbours, 5 in every other room."""
    layers, nb = floor
    rooms = layers["rooms"]
    candidates = [int(r) for r, k in zip(rooms.room_id, rooms.kind) if k == "room"]
    hot = max(candidates, key=lambda r: (len(nb[r]), -r))
    per = {int(r): 5 for r in rooms.room_id}
    per[hot] = 285
    for j in nb[hot]:
        per[j] = 85
    return hot, per, events(rooms, per)


@pytest.mark.parametrize("fdr", [False, True])
def test_one_busy_room_is_hot_with_the_defaults(floor, one_hot, fdr):
    layers, nb = floor
    hot, per, ev = one_hot
    res = stats.hotspots(layers, ev, fdr=fdr)
    lay = res.layer.set_index("room_id")
    assert lay.loc[hot, "gi_bin"] == 3
    assert hot in res.gi.hot(level=3)
    # the classes come from the normal p-values, recomputed here without esda, over the
    # default neighbourhoods (dead-end rooms with the nearest room one door further)
    order = list(res.weights.id_order)
    y = np.array([per[r] for r in order], float)
    hood = naive_neighbourhoods(nb, centroids(layers["rooms"]), stats.DEFAULT_MIN_NEIGHBOURS)
    assert {r: set(res.weights.neighbors[r]) for r in order} == hood
    assert hood[hot] == nb[hot]  # three doors: exactly its door neighbours
    z, p = textbook_gi(y, hood, order)
    np.testing.assert_allclose(res.gi.z, z, rtol=1e-9)
    np.testing.assert_allclose(res.gi.p_norm, p, rtol=1e-6, atol=1e-300)
    np.testing.assert_allclose(res.gi.p, res.gi.p_norm)
    assert res.gi.bin.tolist() == textbook_bins(z, p, fdr).tolist()
    assert z[order.index(hot)] > 7


def test_permutation_p_values_with_fdr_choose_enough_or_refuse(floor, one_hot):
    layers, _ = floor
    hot, _, ev = one_hot
    n = len(layers["rooms"])  # 95 connected regions
    with pytest.raises(ArgumentError, match=f"use at least {stats.permutations_needed(n, 0.05)} "
                                            "permutations"):
        stats.hotspots(layers, ev, fdr=True, p_values="permutation", permutations=999)
    res = stats.hotspots(layers, ev, fdr=True, p_values="permutation")
    assert res.parameters["permutations"] >= stats.permutations_needed(n, 0.01)
    assert res.layer.set_index("room_id").loc[hot, "gi_bin"] == 3
    assert res.parameters["p_values"] == "permutation"


def test_cli_flags_the_hot_room_and_refuses_too_few_permutations(floor, one_hot, tmp_path,
                                                                  capsys):
    layers, _ = floor
    hot, _, ev = one_hot
    io.write_layers(tmp_path / "floor.gpkg", {"rooms": layers["rooms"],
                                              "adjacency": layers["adjacency"]})
    ev.to_file(tmp_path / "ev.gpkg", driver="GPKG")
    out = tmp_path / "hot.gpkg"
    assert cli.main(["hotspots", str(tmp_path / "floor.gpkg"), "--events", str(tmp_path / "ev.gpkg"),
                     "--fdr", "-o", str(out), "-q"]) == 0
    lay = gpd.read_file(out, layer="hotspots").set_index("room_id")
    assert lay.loc[hot, "gi_bin"] == 3
    assert "Gi* hot spots (95 %+): " in capsys.readouterr().out
    bad = tmp_path / "bad.gpkg"
    rc = cli.main(["hotspots", str(tmp_path / "floor.gpkg"), "--events", str(tmp_path / "ev.gpkg"),
                   "--fdr", "--p-values", "permutation", "--permutations", "999", "-o", str(bad),
                   "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and "use at least 3799 permutations" in err and "--p-values normal" in err
    assert not bad.exists()


def five_busy(floor):
    """Five dead-end rooms (one door each) on one corridor: 35-77 events, Poisson(3) elsewhere."""
    layers, nb = floor
    rooms = layers["rooms"]
    kind = dict(zip(rooms.room_id, rooms.kind))
    corridor = max((r for r in nb if kind[r] == "corridor"),
                   key=lambda c: sum(len(nb[j]) == 1 for j in nb[c]))
    five = sorted(j for j in nb[corridor] if len(nb[j]) == 1)[:5]
    rng = np.random.default_rng(1)
    per = {int(r): int(rng.poisson(3)) for r in rooms.room_id}
    for r, k in zip(five, (35, 45, 56, 66, 77)):
        per[r] = k
    return corridor, five, per


def test_five_busy_dead_end_rooms(floor):
    layers, nb = floor
    corridor, five, per = five_busy(floor)
    ev = events(layers["rooms"], per, seed=3)
    res = stats.hotspots(layers, ev)
    lay = res.layer.set_index("room_id")
    # with the defaults all five are hot at 95 % or more (and the 77-event room at 99 %)
    assert (lay.loc[five, "gi_bin"] >= 2).all(), lay.loc[five, ["value", "gi_z", "gi_p"]]
    assert lay.loc[five[-1], "gi_bin"] == 3
    # each is tested with its corridor and the nearest room on it, which is busy
    order = list(res.weights.id_order)
    y = np.array([per[r] for r in order], float)
    hood = naive_neighbourhoods(nb, centroids(layers["rooms"]), stats.DEFAULT_MIN_NEIGHBOURS)
    assert {r: set(res.weights.neighbors[r]) for r in order} == hood
    for r in five:
        assert len(nb[r]) == 1 and corridor in hood[r] and len(hood[r]) >= 2
    assert sum(bool(hood[r] & set(five)) for r in five) >= 4
    z, p = textbook_gi(y, hood, order)
    np.testing.assert_allclose(res.gi.z, z, rtol=1e-9)
    np.testing.assert_allclose(res.gi.p, p, rtol=1e-6, atol=1e-300)
    # the corridor between them (21 doors) keeps its door neighbours, and is hot too
    assert hood[corridor] == nb[corridor] and lay.loc[corridor, "gi_bin"] >= 2
    # plain door contiguity (min_neighbours=1): a dead-end room is tested with its corridor
    # only, z = (x + corridor - 2 xbar) / (s sqrt((2n - 4) / (n - 1))): the 35-event room
    # is not hot there
    plain = stats.hotspots(layers, ev, min_neighbours=1)
    pl = plain.layer.set_index("room_id")
    n, xbar, s = len(y), y.mean(), y.std()
    for r in five:
        zr = (per[r] + per[corridor] - 2 * xbar) / (s * math.sqrt((2 * n - 4) / (n - 1)))
        assert pl.loc[r, "gi_z"] == pytest.approx(zr, rel=1e-9)
    assert pl.loc[five[0], "gi_bin"] == 0 and (pl.loc[five[1:], "gi_bin"] >= 2).all()
    assert plain.parameters["min_neighbours"] == 1 and res.parameters["min_neighbours"] == 2
    # with the permutation p-value a busy dead-end room is tested on its neighbours only:
    # under plain doors that is the quiet corridor, so the 77-event room gets p of about 1
    perm = stats.hotspots(layers, ev, p_values="permutation",
                          min_neighbours=1).layer.set_index("room_id")
    assert perm.loc[five[-1], "gi_p"] > 0.5 and perm.loc[five[-1], "gi_bin"] == 0


def test_cli_min_neighbours(floor, tmp_path, capsys):
    layers, _ = floor
    corridor, five, per = five_busy(floor)
    ev = events(layers["rooms"], per, seed=3)
    io.write_layers(tmp_path / "floor.gpkg", {"rooms": layers["rooms"],
                                              "adjacency": layers["adjacency"]})
    ev.to_file(tmp_path / "ev.gpkg", driver="GPKG")
    bins = {}
    for extra in ([], ["--min-neighbours", "1"]):
        out = tmp_path / f"hot{len(extra)}.gpkg"
        assert cli.main(["hotspots", str(tmp_path / "floor.gpkg"), "--events",
                         str(tmp_path / "ev.gpkg"), *extra, "-o", str(out), "-q"]) == 0
        lay = gpd.read_file(out, layer="hotspots").set_index("room_id")
        bins[len(extra)] = lay.loc[five, "gi_bin"].tolist()
        direct = stats.hotspots(layers, ev, min_neighbours=int(extra[1]) if extra else None)
        np.testing.assert_allclose(lay.loc[five, "gi_z"],
                                   direct.layer.set_index("room_id").loc[five, "gi_z"])
    assert min(bins[0]) >= 2 and bins[2][0] == 0
    capsys.readouterr()
    rc = cli.main(["hotspots", str(tmp_path / "floor.gpkg"), "--events", str(tmp_path / "ev.gpkg"),
                   "--min-neighbours", "-1", "-o", str(tmp_path / "bad.gpkg"), "-q"])
    assert rc == 2 and "min_neighbours must be an integer >= 0" in capsys.readouterr().err
    assert not (tmp_path / "bad.gpkg").exists()
    with pytest.raises(SystemExit):  # 'building hotspots' has the option too (and --help)
        cli.main(["building", "hotspots", "--help"])
    assert "--min-neighbours N" in capsys.readouterr().out


def tiny_floor():
    """A corridor (1) with three dead-end rooms (2, 3, 4) above it, room 5 behind room 4,
    and room 6 with no door::

        5
        4
      2 3 4          6
      1 1 1 1 1
    """
    rooms = gpd.GeoDataFrame({"room_id": [1, 2, 3, 4, 5, 6]}, geometry=[
        box(0, 0, 10, 1), box(0, 1.2, 2, 3.2), box(3, 1.2, 5, 3.2), box(6, 1.2, 8, 3.2),
        box(6, 3.4, 8, 5.4), box(12, 0, 13, 1)], crs=CRS)
    adjacency = pd.DataFrame({"room_a": [1, 1, 1, 4], "room_b": [2, 3, 4, 5]})
    return rooms, adjacency


@pytest.mark.parametrize("k, expected", [
    # centroids 1 (5, .5), 2 (1, 2.2), 3 (4, 2.2), 4 (7, 2.2), 5 (7, 4.4)
    (1, {1: [2, 3, 4], 2: [1], 3: [1], 4: [1, 5], 5: [4], 6: []}),
    # 2: two doors away are 3 (3 m) and 4 (6 m): 3; 3: 2 and 4 both 3 m away: both;
    # 4 has two doors; 5: two doors away is the corridor only
    (2, {1: [2, 3, 4], 2: [1, 3], 3: [1, 2, 4], 4: [1, 5], 5: [1, 4], 6: []}),
    # 4: 3 (3 m) before 2 (6 m); 5: 1 and 4, then of 2 and 3 (three doors) 3, 3.72 m
    (3, {1: [2, 3, 4], 2: [1, 3, 4], 3: [1, 2, 4], 4: [1, 3, 5], 5: [1, 3, 4], 6: []}),
    # 5: every room needs every room it can reach, the corridor too (three doors)
    (5, {1: [2, 3, 4, 5], 2: [1, 3, 4, 5], 3: [1, 2, 4, 5], 4: [1, 2, 3, 5], 5: [1, 2, 3, 4],
         6: []}),
])
def test_min_neighbours_by_hand_on_a_tiny_floor(k, expected):
    rooms, adjacency = tiny_floor()
    before = rooms.copy(), adjacency.copy()
    with pytest.warns(stats.IslandWarning, match="islands: 6"):
        w = stats.room_weights(rooms, adjacency=adjacency, transform="b", min_neighbours=k)
    assert {r: sorted(v) for r, v in w.neighbors.items()} == expected
    assert w.islands == [6]
    pd.testing.assert_frame_equal(rooms, before[0])
    pd.testing.assert_frame_equal(adjacency, before[1])
    nb = {1: {2, 3, 4}, 2: {1}, 3: {1}, 4: {1, 5}, 5: {4}, 6: set()}  # the door graph
    assert {r: sorted(v) for r, v in naive_neighbourhoods(nb, centroids(rooms), k).items()} \
        == expected


@pytest.mark.parametrize("bad", [-1, 2.5, "2", True])
def test_min_neighbours_refused(bad):
    rooms, adjacency = tiny_floor()
    with pytest.raises(ArgumentError, match="min_neighbours must be an integer >= 0"):
        stats.room_weights(rooms, adjacency=adjacency, min_neighbours=bad)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(3, 14), data=st.data(), k=st.integers(0, 9))
def test_min_neighbours_invariants(n, data, k):
    """Every room with a door has at least min(k, rooms it can reach) neighbours, all
    reachable; rooms with k doors or more keep exactly theirs; stats equals the reference."""
    pairs = data.draw(st.sets(st.tuples(st.integers(1, n), st.integers(1, n))
                              .filter(lambda t: t[0] != t[1]), max_size=2 * n))
    xy = data.draw(st.lists(st.tuples(st.integers(0, 20), st.integers(0, 20)),
                            min_size=n, max_size=n))
    rooms = gpd.GeoDataFrame({"room_id": list(range(1, n + 1))},
                             geometry=[box(x, y, x + 0.5, y + 0.5) for x, y in xy], crs=CRS)
    adjacency = pd.DataFrame({"room_a": [a for a, _ in pairs], "room_b": [b for _, b in pairs]},
                             dtype="int64")
    nb = {r: set() for r in range(1, n + 1)}
    for a, b in pairs:
        nb[a].add(b)
        nb[b].add(a)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stats.IslandWarning)
        w = stats.room_weights(rooms, adjacency=adjacency, min_neighbours=k)
    got = {r: set(v) for r, v in w.neighbors.items()}
    assert got == naive_neighbourhoods(nb, centroids(rooms), max(k, 1))
    for r in nb:
        reach, todo = {r}, [r]
        for q in todo:
            for j in nb[q] - reach:
                reach.add(j)
                todo.append(j)
        if not nb[r]:
            assert got[r] == set()
            continue
        assert r not in got[r] and got[r] <= reach
        assert len(got[r]) >= min(k, len(reach) - 1)
        if len(nb[r]) >= k:
            assert got[r] == nb[r]
        assert nb[r] <= got[r]
        # weights: binary stays 1, row-standardised sums to 1
        assert sum(w.weights[r]) == pytest.approx(1.0)


def test_report_quotes_the_p_value_its_table_shows(floor, one_hot):
    layers, _ = floor
    _, _, ev = one_hot
    for p_values in ("normal", "permutation"):
        res = stats.hotspots(layers, ev, p_values=p_values)
        html = report.render_report(res)
        g = res.global_stats
        text = " ".join(g.interpretation())
        quoted = re.findall(r"Moran's I = [-0-9.]+ \(two-sided (\w+) p = ([0-9.e-]+)\)", text)
        assert quoted, text
        kind, value = quoted[0]
        assert kind == ("permutations" if p_values == "permutation" else "normal")
        expected = g.moran_p_norm if p_values == "normal" else min(1.0, 2 * g.moran_p_sim)
        assert value == stats.format_p(expected)
        row = re.search(r"<tr><td class=\"l\">Moran&#x27;s I</td>(.*?)</tr>", html).group(1)
        cells = re.findall(r"<td[^>]*>([^<]*)</td>", row)
        assert value in cells  # the same digits in the table as in the text
        assert value in html.split("Global statistics")[1]
        table = g.table()
        assert table.loc[0, "p"] == pytest.approx(expected)
        assert table.loc[0, "p_values"] == kind


@pytest.mark.parametrize("p", [0.01234, 0.0004567, 0.5])
def test_quoted_p_has_the_tables_digits(floor, one_hot, p):
    import dataclasses

    layers, _ = floor
    g = dataclasses.replace(stats.hotspots(layers, one_hot[2]).global_stats, moran_p_norm=p)
    text = g.interpretation()[0]
    value = re.search(r"two-sided normal p = ([0-9.e-]+)\)", text).group(1)
    table = report._global_table(g)
    row = table.split("Moran&#x27;s I")[1].split("</tr>")[0]
    assert f">{value}</td>" in row, (value, row)
    assert value == {0.01234: "0.012", 0.0004567: "0.000457", 0.5: "0.500"}[p]
