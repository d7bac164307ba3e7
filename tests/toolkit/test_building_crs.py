"""Buildings whose floors come in different CRSs: reprojection onto the first floor's grid."""

import json
import math

import numpy as np
import pytest
from affine import Affine
from rasterio.crs import CRS
from rasterio.enums import Resampling
from rasterio.warp import reproject, transform, transform_bounds
from scipy import ndimage
from shapely.geometry import Point

from indoortopo import io, synthetic
from indoortopo.building import (
    Building,
    Connector,
    Floor,
    building_rooms,
    building_route,
    load_building,
    validate_building,
)
from indoortopo.cli import main
from indoortopo.errors import FloorplanError, FormatError
from indoortopo.topology.vector import pixel_to_map

UTM = "EPSG:25832"
ORIGIN = (413000.0, 5318016.0)  # upper-left corner of the first floor (ETRS89 / UTM 32N)
PIXEL = 0.1  # metres


@pytest.fixture(scope="module")
def office():
    """A 16 m x 24 m office floor at 10 cm (2-pixel walls, 11 regions)."""
    return synthetic.office_floor((160, 240), seed=1, pixel_size=PIXEL)


def utm_plan(free, *, pixel=PIXEL, origin=ORIGIN):
    return io.floorplan_from_array(free, transform=Affine(pixel, 0, origin[0], 0, -pixel, origin[1]), crs=UTM)


def bounds(plan):
    rows, cols = plan.shape
    xy = pixel_to_map(plan.transform, np.array([[0, 0], [0, cols], [rows, 0], [rows, cols]], float))
    return xy[:, 0].min(), xy[:, 1].min(), xy[:, 0].max(), xy[:, 1].max()


def units_per_metre(crs, at):
    """Map units of ``crs`` per ground metre east and north near the UTM point ``at``."""
    xs, ys = transform(CRS.from_string(UTM), CRS.from_string(crs),
                       [at[0], at[0] + 1.0, at[0]], [at[1], at[1], at[1] + 1.0])
    return math.hypot(xs[1] - xs[0], ys[1] - ys[0]), math.hypot(xs[2] - xs[0], ys[2] - ys[0])


def warp(plan, crs, *, metres=PIXEL, shift=0.0):
    """``plan`` resampled (nearest) into ``crs`` with pixels of about ``metres`` on the ground,
    covering the same ground (moved east by ``shift`` times its width)."""
    l, b, r, t = transform_bounds(CRS.from_wkt(plan.crs), CRS.from_string(crs), *bounds(plan), densify_pts=21)
    ux, uy = units_per_metre(crs, ORIGIN)
    px, py = metres * ux, metres * uy
    cols, rows = math.ceil((r - l) / px), math.ceil((t - b) / py)
    dst = Affine(px, 0, l, 0, -py, t)
    out = np.zeros((rows, cols), np.uint8)
    reproject(plan.free.view(np.uint8), out, src_transform=plan.transform, src_crs=CRS.from_wkt(plan.crs),
              dst_transform=dst, dst_crs=CRS.from_string(crs), resampling=Resampling.nearest)
    moved = Affine(px, 0, l + shift * (r - l), 0, -py, t)
    return io.floorplan_from_array(out.astype(bool), transform=moved, crs=crs)


def deepest(free, labels=None, label=None):
    """(row, col) of the free pixel farthest from any wall (within ``label`` if given)."""
    dist = ndimage.distance_transform_cdt(free, metric="chessboard")
    if label is not None:
        dist = np.where(labels == label, dist, 0)
    return np.unravel_index(int(np.argmax(dist)), free.shape)


def centre_xy(plan, rc):
    x, y = pixel_to_map(plan.transform, np.array([rc], float) + 0.5)[0]
    return float(x), float(y)


def connectors(office, p0):
    corridor = office.kinds.index("corridor") + 1
    stairs = centre_xy(p0, deepest(office.free, office.labels, corridor))
    rooms = [k + 1 for k, kind in enumerate(office.kinds) if kind == "room"]
    elevator = centre_xy(p0, deepest(office.free, office.labels, rooms[-1]))
    return [Connector("S", "stairs", ["F0", "F1"], Point(stairs)),
            Connector("E", "elevator", ["F0", "F1"], Point(elevator))], rooms


def iou(a, b):
    return np.count_nonzero(a & b) / np.count_nonzero(a | b)


def write_building(tmp_path, office, crs, *, floor1=None):
    """F0 as a UTM GeoTIFF, F1 (default: the same floor warped into ``crs``) as a GeoTIFF."""
    p0 = utm_plan(office.free)
    p1 = floor1 or warp(p0, crs)
    for name, p in (("f0.tif", p0), ("f1.tif", p1)):
        io.write_raster(tmp_path / name, p.free.astype(np.uint8) * 255, transform=p.transform, crs=p.crs)
    conns, _ = connectors(office, p0)
    feats = [{"type": "Feature", "geometry": c.geometry.__geo_interface__,
              "properties": {"id": c.id, "kind": c.kind, "floors": list(c.floors)}} for c in conns]
    (tmp_path / "conn.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    spec = {"name": "crs", "floors": [{"id": "F0", "level": 0, "raster": "f0.tif"},
                                      {"id": "F1", "level": 1, "raster": "f1.tif"}],
            "connectors": "conn.geojson"}
    path = tmp_path / "building.json"
    path.write_text(json.dumps(spec))
    return path, spec


def rewrite(path, spec, **floor1):
    spec = json.loads(json.dumps(spec))
    spec["floors"][1].update(floor1)
    path.write_text(json.dumps(spec))
    return path


# --------------------------------------------------------------------------- reprojection


@pytest.mark.parametrize("crs", ["EPSG:4326", "EPSG:3857"])
def test_floor_in_another_crs_is_reprojected_onto_the_first_floors_grid(tmp_path, office, crs, capsys):
    path, _ = write_building(tmp_path, office, crs)
    b = load_building(path)
    f0, f1 = b.floor("F0"), b.floor("F1")
    assert f0.reprojected == "" and f1.reprojected.startswith(f"reprojected from {crs} onto the grid of floor 'F0'")
    assert "about 0.1 m became pixels of 0.1 m" in f1.reprojected
    assert f1.plan.shape == f0.plan.shape and f1.plan.transform == f0.plan.transform
    assert CRS.from_wkt(f1.plan.crs) == CRS.from_string(UTM) and b.crs == f0.plan.crs
    assert str(tmp_path / "f1.tif") in f1.plan.source and "reprojected from" in f1.plan.source
    assert iou(f1.plan.free, f0.plan.free) > 0.95
    # every connector has its access pixel on both floors
    assert b.problems() == []
    assert all(b.access(c, f) is not None for c in ("S", "E") for f in ("F0", "F1"))
    probs = validate_building(path)
    assert [(p.severity, p.where) for p in probs] == [("info", "floor F1")]
    assert main(["building", "validate", "-q", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"info: floor F1: reprojected from {crs}" in out and "ok (0 warning(s))" in out


def test_reprojected_floor_has_the_same_rooms_and_routes_across_floors(tmp_path, office):
    p0 = utm_plan(office.free)
    conns, rooms = connectors(office, p0)
    b = Building([Floor("F0", 0, 0.0, p0), Floor("F1", 1, 3.0, warp(p0, "EPSG:4326"))], conns)
    twin = Building([Floor("F0", 0, 0.0, p0), Floor("F1", 1, 3.0, p0)], conns)
    res = building_rooms(b)
    n0, n1 = res.floors["F0"].rooms.count, res.floors["F1"].rooms.count
    assert n0 == n1 == building_rooms(twin).floors["F0"].rooms.count
    start = (*centre_xy(p0, deepest(office.free, office.labels, rooms[0])), "F0")
    goal = (*centre_xy(p0, deepest(office.free, office.labels, rooms[3])), "F1")
    route = building_route(b, start, goal)
    same = building_route(twin, start, goal)
    assert [leg.floor for leg in route.legs] == ["F0", "F1"]
    assert [t.connector for t in route.transfers] == [t.connector for t in same.transfers]
    assert route.length == pytest.approx(same.length, rel=0.03)


def test_floor_in_the_same_crs_keeps_its_own_grid(office):
    """Same CRS, other origin and pixel size: no resampling, the floors meet through map coordinates."""
    p0 = utm_plan(office.free)
    fine = np.kron(office.free, np.ones((2, 2), bool))
    p1 = utm_plan(np.pad(fine, ((6, 0), (0, 10))), pixel=PIXEL / 2, origin=(ORIGIN[0], ORIGIN[1] + 0.3))
    conns, rooms = connectors(office, p0)
    b = Building([Floor("F0", 0, 0.0, p0), Floor("F1", 1, 3.0, p1)], conns)
    assert b.floor("F1").plan is p1 and b.floor("F1").reprojected == ""
    assert b.problems() == []
    r0, r1 = b.access("S", "F0"), b.access("S", "F1")
    assert 2 * r0[0] + 6 <= r1[0] <= 2 * r0[0] + 7 and 2 * r0[1] <= r1[1] <= 2 * r0[1] + 1
    start = (*centre_xy(p0, deepest(office.free, office.labels, rooms[0])), "F0")
    goal = (*centre_xy(p0, deepest(office.free, office.labels, rooms[3])), "F1")
    assert [leg.floor for leg in building_route(b, start, goal).legs] == ["F0", "F1"]


def test_coarser_floor_is_upsampled(office):
    p0 = utm_plan(office.free)
    b = Building([Floor("F0", 0, 0.0, p0), Floor("F1", 1, 3.0, warp(p0, "EPSG:3857", metres=0.19))])
    f1 = b.floor("F1")
    assert "about 0.19 m became pixels of 0.1 m" in f1.reprojected
    assert iou(f1.plan.free, p0.free) > 0.9


# --------------------------------------------------------------------------- errors


def test_floor_without_crs_cannot_be_aligned(office):
    p0 = utm_plan(office.free)
    local = io.floorplan_from_array(office.free, transform=p0.transform)
    with pytest.raises(FloorplanError, match=r"floor 'F1' has no CRS but floor 'F0' is in EPSG:25832.*cannot "
                                             r"be aligned.*world file.*'crs: EPSG:25832' on floor 'F1'"):
        Building([Floor("F0", 0, 0.0, p0), Floor("F1", 1, 3.0, local)])
    with pytest.raises(FloorplanError, match=r"floor 'F0' \(the first floor, which sets the building's CRS\) "
                                             r"has no CRS but floor 'F1' is in EPSG:25832"):
        Building([Floor("F0", 0, 0.0, local), Floor("F1", 1, 3.0, p0)])


def test_crs_key_gives_a_world_file_raster_its_crs(tmp_path, office):
    path, spec = write_building(tmp_path, office, UTM)
    p0 = utm_plan(office.free)
    io.write_png(tmp_path / "f1.png", office.free)
    a, b, c, d, e, f = p0.transform[:6]
    (tmp_path / "f1.pgw").write_text(f"{a}\n{d}\n{b}\n{e}\n{c + a / 2}\n{f + e / 2}\n")
    rewrite(path, spec, raster="f1.png")
    msgs = [str(p) for p in validate_building(path)]
    assert len(msgs) == 1 and "floor 'F1' has no CRS but floor 'F0' is in EPSG:25832" in msgs[0]
    assert "'crs: EPSG:25832' on floor 'F1'" in msgs[0]
    with pytest.raises(FormatError, match="1 error"):
        load_building(path)
    bld = load_building(rewrite(path, spec, raster="f1.png", crs=UTM))
    f1 = bld.floor("F1")
    assert f1.reprojected == "" and f1.plan.transform == p0.transform and np.array_equal(f1.plan.free, office.free)
    assert "crs EPSG:25832 from the building file" in f1.plan.source
    assert validate_building(path) == []


@pytest.mark.parametrize("raster, key, match", [
    ("f1.tif", {"crs": "EPSG:3857"}, r"'crs: EPSG:3857' contradicts the raster's own CRS, EPSG:25832"),
    ("f1.tif", {"crs": "EPSG:25832"}, None),
    ("f1.tif", {"crs": "EPSG:999999"}, r"'crs: EPSG:999999' is not a coordinate reference system"),
    ("plain.png", {"crs": "EPSG:25832"}, r"no georeferencing \(pixel units\).*add a world file"),
    ("plain.png", {"crs": "EPSG:25832", "pixel_size": 0.1}, r"cannot be combined with pixel_size"),
])
def test_bad_crs_keys(tmp_path, office, raster, key, match):
    path, spec = write_building(tmp_path, office, UTM)
    io.write_png(tmp_path / "plain.png", office.free)
    rewrite(path, spec, raster=raster, **key)
    probs = [p for p in validate_building(path) if p.severity == "error"]
    if match is None:
        assert probs == []
        return
    probs = [p for p in probs if p.where == "floor F1"]  # the connectors then miss floor F1 too
    assert len(probs) == 1
    assert probs[0].message.startswith(f"raster {raster}: ")
    with pytest.raises(FormatError, match=match):
        load_building(path)


def test_crs_without_transformation_cannot_be_aligned(office):
    site = ('ENGCRS["site grid",EDATUM["site"],CS[Cartesian,2],AXIS["x",east,ORDER[1],LENGTHUNIT["metre",1]],'
            'AXIS["y",north,ORDER[2],LENGTHUNIT["metre",1]]]')
    p0 = utm_plan(office.free)
    p1 = io.floorplan_from_array(office.free, transform=p0.transform, crs=site)
    with pytest.raises(FloorplanError, match=r"floor 'F1' is in 'site grid' and floor 'F0' \(the first floor.*\) "
                                             r"is in EPSG:25832, and there is no transformation between them.*"
                                             r"cannot be aligned.*gdalwarp -t_srs EPSG:25832"):
        Building([Floor("F0", 0, 0.0, p0), Floor("F1", 1, 3.0, p1)])


def test_floor_elsewhere_does_not_overlap(office):
    p0 = utm_plan(office.free)
    far = io.floorplan_from_array(office.free, transform=Affine(0.15, 0, 1.0e6, 0, -0.15, 6.0e6), crs="EPSG:3857")
    with pytest.raises(FloorplanError, match=r"floor 'F1' is in EPSG:3857 and floor 'F0' .* is in EPSG:25832; "
                                             r"reprojected into EPSG:25832, floor 'F1' \(x .*\) does not overlap "
                                             r"floor 'F0' \(x 413000\.\.413024, y 5318000\.\.5318016\)"):
        Building([Floor("F0", 0, 0.0, p0), Floor("F1", 1, 3.0, far)])


def test_partial_overlap(office):
    p0 = utm_plan(office.free)
    with pytest.raises(FloorplanError, match=r"only \d+\.\d% of the walkable area of floor 'F1' lies on the "
                                             r"raster of floor 'F0' \(at least 50% must\)"):
        Building([Floor("F0", 0, 0.0, p0), Floor("F1", 1, 3.0, warp(p0, "EPSG:3857", shift=0.7))])
    b = Building([Floor("F0", 0, 0.0, p0), Floor("F1", 1, 3.0, warp(p0, "EPSG:3857", shift=0.2))])
    (warning,) = [p for p in b.problems() if "unreachable" not in p.message]  # no connectors here
    assert warning.severity == "warning" and warning.where == "floor F1"
    share = float(warning.message.split("%")[0])
    assert 10 < share < 30 and "was cut off" in warning.message and "extend the raster of floor 'F0'" in warning.message
    assert "was cut off" in b.floor("F1").reprojected
    # the part of floor F1 that stayed is where it was moved to
    assert not b.floor("F1").plan.free[:, :40].any()


def test_much_finer_floor_is_refused(office):
    p0 = utm_plan(office.free)
    fine = warp(p0, "EPSG:3857", metres=PIXEL / 4)
    with pytest.raises(FloorplanError, match=r"the pixels of floor 'F1' are about 0\.025 m and the grid of floor "
                                             r"'F0' has 0\.1 m pixels, 4 times coarser \(at most 2 is resampled\).*"
                                             r"gdalwarp -t_srs EPSG:25832 -tr 0\.025"):
        Building([Floor("F0", 0, 0.0, p0), Floor("F1", 1, 3.0, fine)])
    # just within the limit
    b = Building([Floor("F0", 0, 0.0, p0), Floor("F1", 1, 3.0, warp(p0, "EPSG:3857", metres=PIXEL / 1.9))])
    assert b.floor("F1").reprojected
