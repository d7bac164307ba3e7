"""indoortopo.stats.report: the HTML hotspot report of a building (a section per floor, one for the building)."""

import base64
import html
import io as _bio
import re

import geopandas as gpd
import numpy as np
import pytest

from indoortopo.building import sample as bs
from indoortopo import io, stats
from indoortopo.stats import report
from indoortopo.building import Building, building_room_graph, building_rooms, load_building
from indoortopo.stats import building_hotspots, floor_summary
from indoortopo.cli import main
from indoortopo.errors import ArgumentError, OutputPathError

PERMUTATIONS = 999


@pytest.fixture(scope="module")
def brooms():
    return building_rooms(load_building(bs.building_path()))


@pytest.fixture(scope="module")
def events(brooms):
    """25 events in each room of the two stairwells and the elevator shafts (both floors) and
    their door neighbours, 0-2 in every other room; each event knows its floor."""
    rooms, adj = building_room_graph(brooms)
    uid = {(f, int(r)): int(u) for f, r, u in zip(rooms["floor"], rooms["floor_room"], rooms["room_id"])}
    core = {uid[(v["floor_a"], v["room_a"])] for v in brooms.vertical} | {
        uid[(v["floor_b"], v["room_b"])] for v in brooms.vertical}
    busy = set(core)
    for a, b, kind in zip(adj["room_a"], adj["room_b"], adj["kind"]):
        if kind == "door" and (a in core or b in core):
            busy |= {int(a), int(b)}
    rng = np.random.default_rng(7)
    pts, floors = [], []
    for rid, fl, geom in zip(rooms["room_id"], rooms["floor"], rooms.geometry):
        n = 25 if rid in busy else int(rng.integers(0, 3))
        pts += [geom.representative_point()] * n
        floors += [fl] * n
    return gpd.GeoDataFrame({"floor": floors}, geometry=pts, crs=rooms.crs)


@pytest.fixture(scope="module")
def result(brooms, events):
    return building_hotspots(brooms, events, permutations=PERMUTATIONS, seed=0,
                             provenance={"events_file": "fixes.gpkg"})


# ---------------------------------------------------------------- parsing the page


def _sections(text):
    """{"building": body, "F1": body, ...} of the <section> elements, in page order."""
    out = {}
    for attrs, body in re.findall(r"<section ([^>]*)>(.*?)</section>", text, flags=re.S):
        kind = re.search(r'class="([^"]+)"', attrs).group(1)
        if kind == "floor":
            key = html.unescape(re.search(r'data-floor="([^"]*)"', attrs).group(1))
        else:
            key = kind
        assert key not in out, key
        out[key] = body
    return out


def _tables(body):
    """Every <table> of ``body`` as a list of rows of cell texts (the header row first)."""
    tables = []
    for t in re.findall(r"<table>(.*?)</table>", body, flags=re.S):
        rows = [[html.unescape(c) for c in re.findall(r"<t[hd][^>]*>(.*?)</t[hd]>", r, flags=re.S)]
                for r in re.findall(r"<tr>(.*?)</tr>", t, flags=re.S)]
        tables.append(rows)
    return tables


def _table_with(body, first_header):
    found = [t for t in _tables(body) if t and t[0] and t[0][0] == first_header]
    assert len(found) == 1, (first_header, [t[0] for t in _tables(body)])
    return found[0]


def _images(body):
    return re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', body)


def _num(text):
    return float(text)


# ---------------------------------------------------------------- tests


def test_report_has_a_section_per_floor_and_one_for_the_building(result, brooms, tmp_path):
    import matplotlib.image as mpimg

    path = report.write_building_report(result, tmp_path / "building.html", brooms=brooms)
    assert path == tmp_path / "building.html" and path.is_file()
    text = path.read_text(encoding="utf-8")
    assert text.startswith("<!DOCTYPE html>") and text.rstrip().endswith("</html>")
    assert "<script" not in text and "http://" not in text and "https://" not in text
    sections = _sections(text)
    assert list(sections) == ["building", "F1", "F2"]
    assert "<title>Indoor hotspot report: Sample office</title>" in text
    for floor in ("F1", "F2"):
        body = sections[floor]
        assert f"<h2>Floor {floor} (level {0 if floor == 'F1' else 1}, " in body
        imgs = _images(body)
        assert len(imgs) == 1, floor
        img = mpimg.imread(_bio.BytesIO(base64.b64decode(imgs[0])), format="png")
        assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 500
        rgb = img[..., :3]
        hot = np.zeros(rgb.shape[:2], bool)
        for colour in (report.GI_COLOURS[3][0], report.GI_COLOURS[2][0]):
            c = np.array([int(colour[i:i + 2], 16) / 255 for i in (1, 3, 5)])
            hot |= np.abs(rgb - c).max(axis=2) < 0.03
        # a hot room (Gi_Bin 3 or 2) is on the map, not only in the legend (about 160 px each)
        assert hot.sum() > 1000, floor
    building = sections["building"]
    imgs = _images(building)
    assert len(imgs) == 1  # the Moran scatter plot
    assert base64.b64decode(imgs[0])[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(_images(text)) == 3  # nothing outside the sections
    words = html.unescape(building)
    for part in ("Totals per floor", "Global autocorrelation over the whole building", "Moran's I",
                 "Geary's C", "Weights", "vertical adjacency", "Vertical neighbour pairs"):
        assert part in words, part
    rest = html.unescape(text.split("</section>")[-1])
    assert "Method and parameters" in rest and "fixes.gpkg" in rest and "EPSG:25832" in rest


def test_numbers_in_the_tables_are_the_results(result, brooms, tmp_path):
    text = report.write_building_report(result, tmp_path / "b.html", brooms=brooms).read_text(
        encoding="utf-8")
    sections = _sections(text)
    lay = result.layer.set_index("room_key")
    summary = floor_summary(result).set_index("floor")
    # per floor: counts, and the table of hot and cold rooms (|Gi_Bin| >= 2)
    for floor in ("F1", "F2"):
        body = sections[floor]
        counts = _table_with(body, "rooms")
        assert counts[0] == ["rooms", "events", "hot spots", "cold spots", "mean value"]
        on = result.layer[result.layer["floor"] == floor]
        row = counts[1]
        assert int(row[0]) == summary.loc[floor, "rooms"] == len(on)
        assert int(row[1]) == int(on["n_events"].sum())
        assert int(row[2]) == summary.loc[floor, "hot"] and int(row[3]) == summary.loc[floor, "cold"]
        assert _num(row[4]) == pytest.approx(summary.loc[floor, "mean_value"], abs=5e-4)
        table = _table_with(body, "room_key")
        header, rows = table[0], table[1:]
        assert header == list(report.FLOOR_TABLE_COLUMNS)
        want = on.loc[on["gi_bin"].abs() >= 2, "room_key"]
        assert len(want) >= 1, floor  # the planted cluster is found on every floor
        assert sorted(r[0] for r in rows) == sorted(want)
        assert len(rows) == int(row[2]) + int(row[3])
        z = [_num(r[header.index("gi_z")]) for r in rows]
        assert z == sorted(z, reverse=True)
        for r in rows:
            room = lay.loc[r[0]]
            cell = dict(zip(header, r))
            assert int(cell["room_id"]) == room["room_id"]
            assert _num(cell["value"]) == pytest.approx(room["value"], abs=5e-4)
            assert int(float(cell["n_events"])) == room["n_events"]
            assert _num(cell["gi_z"]) == pytest.approx(room["gi_z"], abs=5e-4)
            assert _num(cell["gi_p"]) == pytest.approx(room["gi_p"], abs=5e-4)
            assert int(cell["gi_bin"]) == room["gi_bin"]
            assert cell["lisa_cl"] == room["lisa_cl"]
    # the building: totals per floor (the last row is the building), Moran's I, the weights
    body = sections["building"]
    totals = _table_with(body, "floor")
    assert [r[0] for r in totals[1:]] == ["F1", "F2", "building"]
    for r in totals[1:]:
        cells = dict(zip(totals[0], r))
        assert int(cells["rooms"]) == summary.loc[r[0], "rooms"]
        assert int(cells["hot spots"]) == summary.loc[r[0], "hot"]
        assert int(cells["cold spots"]) == summary.loc[r[0], "cold"]
        assert _num(cells["mean value"]) == pytest.approx(summary.loc[r[0], "mean_value"], abs=5e-4)
    building_events = int(dict(zip(totals[0], totals[-1]))["events"])
    assert building_events == int(result.layer["n_events"].sum()) == result.provenance["events_inside"]
    glob = _table_with(body, "statistic")
    moran = dict(zip(glob[0], glob[1]))
    assert moran["statistic"] == "Moran's I"
    assert _num(moran["value"]) == pytest.approx(result.global_stats.moran_i, abs=5e-4)
    assert _num(moran["z"]) == pytest.approx(result.global_stats.moran_z, abs=5e-4)
    assert _num(moran["p (permutations, two-sided)"]) == pytest.approx(
        min(1.0, 2 * result.global_stats.moran_p_sim), abs=5e-4)
    weights = {r[0]: r[1] for r in _table_with(body, "weights")[1:]}
    pairs = report.neighbour_pairs(result)
    assert int(weights["neighbour pairs"]) == len(pairs)
    assert int(weights["vertical pairs (between floors)"]) == int(pairs["vertical"].sum()) == 2
    assert int(weights["pairs on one floor"]) == len(pairs) - 2
    assert weights["vertical adjacency"].startswith("on:")
    assert weights["weights"].startswith("doors (") and "row-standardised" in weights["weights"]
    vert = _table_with(body, "room_key_a")
    assert sorted(r[-1] for r in vert[1:]) == ["E1 (elevator)", "S1 (stairs)"]


def test_neighbour_pairs_follow_the_weights(result, brooms, events):
    pairs = report.neighbour_pairs(result)
    assert (pairs["room_a"] < pairs["room_b"]).all()
    assert not pairs.duplicated(["room_a", "room_b"]).any()
    # every neighbour link of the weights, once (a dead-end room's extra neighbour is one-way)
    assert set(zip(pairs["room_a"], pairs["room_b"])) == {
        (min(i, j), max(i, j)) for i, v in result.weights.neighbors.items() for j in v}
    vert = pairs[pairs["vertical"]]
    got = {tuple(sorted((a, b))) for a, b in zip(vert["room_key_a"], vert["room_key_b"])}
    want = {tuple(sorted((f"{v['floor_a']}:{v['room_a']}", f"{v['floor_b']}:{v['room_b']}")))
            for v in brooms.vertical}
    assert got == want and len(got) == 2
    assert (vert["floor_a"] != vert["floor_b"]).all()
    # without the connectors, plain doors lose exactly the two vertical pairs (the default
    # would then give the stair rooms, now dead ends, a neighbour one door further)
    plain = building_hotspots(brooms, events, permutations=99, seed=0, min_neighbours=1)
    flat = building_hotspots(brooms, events, vertical=False, permutations=99, seed=0,
                             min_neighbours=1)
    flat_pairs = report.neighbour_pairs(flat)
    assert not flat_pairs["vertical"].any()
    assert len(flat_pairs) == len(report.neighbour_pairs(plain)) - 2
    text = html.unescape(report.render_building_report(flat))
    assert "off: neighbours only through doors on one floor" in text
    assert "Vertical neighbour pairs" not in text
    knn = building_hotspots(brooms, events, weights="knn:3", permutations=99, seed=0)
    assert "not used: knn weights stay on one floor" in html.unescape(report.render_building_report(knn))


def test_without_brooms_and_with_a_title(result):
    text = report.render_building_report(result, title="Level survey <2024>")
    assert "<title>Level survey &lt;2024&gt;</title>" in text
    assert list(_sections(text)) == ["building", "F1", "F2"]
    vert = _table_with(_sections(text)["building"], "room_key_a")
    assert vert[0] == ["room_key_a", "room_key_b", "room_a", "room_b"]  # no connector names


def test_bad_output_paths_fail_first_and_leave_nothing(result, tmp_path):
    with pytest.raises(OutputPathError, match="does not exist"):
        report.write_building_report(result, tmp_path / "nope" / "b.html")
    with pytest.raises(OutputPathError, match=r"must end in \.html or \.htm"):
        report.write_building_report(result, tmp_path / "b.pdf")
    (tmp_path / "dir.html").mkdir()
    with pytest.raises(OutputPathError, match="is a folder"):
        report.write_building_report(result, tmp_path / "dir.html")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir.html"]


def test_a_failed_write_keeps_the_old_file(result, brooms, tmp_path, monkeypatch):
    path = tmp_path / "b.html"
    path.write_text("old report", encoding="utf-8")

    def broken_open(file, mode="r", *args, **kwargs):
        fh = open(file, mode, *args, **kwargs)
        fh.write(b"<!DOCTYPE html> half" if "b" in mode else "<!DOCTYPE html> half")
        fh.close()
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(io.outputs, "open", broken_open, raising=False)
    with pytest.raises(OSError, match="No space left"):
        report.write_building_report(result, path, brooms=brooms)
    monkeypatch.undo()
    assert path.read_text(encoding="utf-8") == "old report"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.html"]  # no temporary left


def test_bad_results_and_brooms(result, brooms, tmp_path):
    one_floor = stats.hotspots(brooms.floors["F1"].layers, field="area", permutations=9, seed=0)
    with pytest.raises(ArgumentError, match="building_hotspots .* of one floor; write_report"):
        report.write_building_report(one_floor, tmp_path / "b.html")
    with pytest.raises(ArgumentError, match="got dict"):
        report.render_building_report({"layer": None})
    with pytest.raises(ArgumentError, match="brooms must be the indoortopo.building.BuildingRooms"):
        report.render_building_report(result, brooms=brooms.layers)
    other = building_rooms(Building([brooms.building.floors[0]], [], name="one floor"))
    with pytest.raises(ArgumentError, match="brooms has the floors F1 but the result the floors F1, F2"):
        report.write_building_report(result, tmp_path / "b.html", brooms=other)
    assert list(tmp_path.iterdir()) == []


def test_cli_building_hotspots_report(tmp_path, events, capsys):
    events.to_file(tmp_path / "events.gpkg", driver="GPKG")
    out, page = tmp_path / "hot.gpkg", tmp_path / "hot.html"
    assert main(["building", "hotspots", str(bs.building_path()), "--events",
                 str(tmp_path / "events.gpkg"), "--permutations", "99", "-o", str(out),
                 "--report", str(page), "-q"]) == 0
    lay = gpd.read_file(out, layer="hotspots")
    text = page.read_text(encoding="utf-8")
    sections = _sections(text)
    assert list(sections) == ["building", "F1", "F2"]
    for floor in ("F1", "F2"):
        counts = _table_with(sections[floor], "rooms")
        on = lay[lay["floor"] == floor]
        assert int(counts[1][0]) == len(on) and int(counts[1][1]) == int(on["n_events"].sum())
        assert int(counts[1][2]) == int((on["gi_bin"] >= 2).sum())
    assert "E1 (elevator)" in text  # the CLI passes the rooms: connectors are named
    assert "events.gpkg" in text and "sample_building.yaml" in text
    assert "building" in capsys.readouterr().out
    # a bad report path fails before any work, and nothing is written
    bad = tmp_path / "bad"
    bad.mkdir()
    assert main(["building", "hotspots", str(bs.building_path()), "--events",
                 str(tmp_path / "events.gpkg"), "-o", str(bad / "hot.gpkg"),
                 "--report", str(bad / "hot.txt"), "-q"]) == 2
    assert "must end in .html or .htm" in capsys.readouterr().err
    assert list(bad.iterdir()) == []


def test_events_in_another_crs_are_counted_on_their_floor(brooms, events, result):
    # the floors are shifted apart in the rooms' map units: events in degrees are reprojected first
    moved = building_hotspots(brooms, events.to_crs("EPSG:4326"), permutations=PERMUTATIONS, seed=0)
    assert moved.layer["n_events"].tolist() == result.layer["n_events"].tolist()
    assert moved.layer["n_events"].sum() == len(events)
    assert moved.global_stats.moran_i == pytest.approx(result.global_stats.moran_i, rel=1e-12)
