import numpy as np
import pytest
from affine import Affine
from shapely.geometry import Point
from shapely.ops import unary_union

from indoortopo.topology import vector
from indoortopo.topology.pyramid import contraction_pyramid
from indoortopo.topology.rooms import segment_rooms
from indoortopo.synthetic import office_floor
from indoortopo.topology.tree import component_tree

CRS = "EPSG:25832"


def two_rooms():
    free = np.zeros((9, 19), dtype=bool)
    free[1:8, 1:9] = True
    free[1:8, 10:18] = True
    free[3:6, 9] = True
    return free


def test_pixel_to_map_uses_the_affine_convention():
    t = Affine(0.5, 0, 1000, 0, -0.25, 2000)
    np.testing.assert_allclose(vector.pixel_to_map(t, [[0, 0], [2, 4]]), [[1000, 2000], [1002, 1999.5]])


def test_room_and_door_layers_in_map_units():
    t = Affine(0.5, 0, 1000, 0, -0.25, 2000)  # non-square pixels: 0.5 wide, 0.25 high
    rooms = segment_rooms(two_rooms())
    layers = vector.room_layers(rooms, transform=t, crs=CRS)
    r, d, a = layers["rooms"], layers["doors"], layers["adjacency"]
    assert r.crs.to_epsg() == 25832 and d.crs.to_epsg() == 25832
    assert list(r.room_id) == [1, 2] and r.geometry.is_valid.all()
    assert r.area.sum() == pytest.approx(two_rooms().sum() * 0.125)
    np.testing.assert_allclose(r.geometry.area, r.area)
    # the door is 3 pixels high: 0.75 map units wide, at x = 1000 + 9.5 * 0.5
    assert len(d) == 1 and d.width[0] == pytest.approx(0.75)
    assert d.geometry[0].coords[0][0] == pytest.approx(1004.75)
    assert [d.room_a[0], d.room_b[0]] == [1, 2]
    line = a.geometry[0]
    assert len(line.coords) == 3 and r.geometry[0].contains(Point(line.coords[0]))
    assert r.geometry[1].contains(Point(line.coords[-1]))
    assert list(r.door_count) == [1, 1]
    assert all(len(name) <= 10 for layer in layers.values() for name in layer.columns)


def test_office_floor_polygons_partition_the_free_space():
    plan = office_floor((300, 400), seed=3, pixel_size=0.05)
    t = Affine(0.05, 0, 500000, 0, -0.05, 5300000)
    rooms = segment_rooms(plan.free)
    layers = vector.room_layers(rooms, transform=t, crs=CRS)
    r, d = layers["rooms"], layers["doors"]
    assert r.geometry.is_valid.all()
    assert r.area.sum() == pytest.approx(plan.free.sum() * 0.0025)
    assert unary_union(list(r.geometry)).area == pytest.approx(r.area.sum())  # no overlaps
    for door in d.itertuples():
        assert door.room_a != door.room_b
        for room in (door.room_a, door.room_b):
            assert r.geometry[room - 1].distance(door.geometry) < 0.051
        assert 0.0 < door.width < 10.0


def test_component_and_tree_layers():
    t = Affine(1, 0, 0, 0, -1, 9)
    p = contraction_pyramid(two_rooms())
    assert p.components(1).count == 1  # the door's middle pixel survives layer 1
    comps = vector.component_layer(p.components(2), transform=t, crs=None)
    assert len(comps) == 2 and comps.area.sum() == p.layer(2).sum()
    tree = component_tree(p)
    tl = vector.tree_layers(tree, transform=t, crs=CRS)
    assert len(tl["nodes"]) == tree.n_nodes and len(tl["links"]) == tree.n_nodes - 1
    assert tl["nodes"].kernel.sum() == 2


def test_plans_without_crs_get_a_local_engineering_crs(tmp_path):
    import geopandas as gpd
    from indoortopo import io
    rooms = segment_rooms(two_rooms())
    metric = vector.room_layers(rooms, transform=Affine(0.1, 0, 0, 0, -0.1, 0.9), crs=None)
    pixels = vector.room_layers(rooms, transform=Affine.identity(), crs=None)
    assert metric["rooms"].crs.name == "Local floorplan frame (metres)"
    assert pixels["rooms"].crs.name == "Floorplan pixel grid"
    io.write_layers(tmp_path / "m.gpkg", metric)
    back = gpd.read_file(tmp_path / "m.gpkg", layer="rooms")
    assert not back.crs.is_geographic  # GeoPackage's default would be "Undefined geographic SRS"
    assert back.area.sum() == pytest.approx(two_rooms().sum() * 0.01)


# --- polygons from the boundary tracer, against rasterio's polygonizer --------------------------

import rasterio.features  # noqa: E402
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra.numpy import arrays  # noqa: E402
from shapely.geometry import shape  # noqa: E402
from shapely.validation import explain_validity, make_valid  # noqa: E402

NORTH_UP = Affine(0.5, 0, 100, 0, -0.25, 50)  # negative determinant, non-square pixels
TRANSFORMS = [NORTH_UP, Affine.identity(),  # positive determinant: rings are reversed
              Affine(0.3, -0.4, 7, 0.4, 0.3, -2)]  # rotated


def rasterio_polygons(labels, count, transform):
    """The former implementation of ``vector._polygons``: GDAL's polygonizer, dissolved per label."""
    parts = [[] for _ in range(count)]
    lab = labels.astype(np.int32, copy=False)
    for geom, value in rasterio.features.shapes(lab, mask=lab > 0, connectivity=4,
                                                transform=transform):
        parts[int(value) - 1].append(shape(geom))
    out = []
    for p in parts:
        g = p[0] if len(p) == 1 else unary_union(p)
        out.append(g if g.is_valid else make_valid(g))
    return out


def parts_of(g):
    return [] if g.is_empty else list(getattr(g, "geoms", [g]))


def corners_only(ring):
    xy = np.asarray(ring.coords)[:-1]
    u = np.roll(xy, -1, axis=0) - xy
    v = np.roll(u, -1, axis=0)
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    return bool((np.abs(cross) > 1e-9 * (np.hypot(*u.T) * np.hypot(*v.T))).all())


def assert_matches_rasterio(labels, count=None, transform=NORTH_UP):
    labels = np.asarray(labels, dtype=np.int32)
    count = int(labels.max()) if count is None else count
    ref = rasterio_polygons(labels, count, transform)
    new = vector._polygons(labels, count, transform)
    assert len(new) == count
    for k, (r, g) in enumerate(zip(ref, new), 1):
        if r.is_empty:
            assert g.is_empty
            continue
        assert g.is_valid, (k, explain_validity(g))
        assert g.geom_type == r.geom_type, k
        assert g.symmetric_difference(r).area <= 1e-9 * r.area, k
        assert g.area == pytest.approx(r.area, rel=1e-12), k
        assert len(parts_of(g)) == len(parts_of(r)), k
        assert sorted(len(p.interiors) for p in parts_of(g)) == \
            sorted(len(p.interiors) for p in parts_of(r)), k
        for p in parts_of(g):
            assert p.exterior.is_ccw and not any(h.is_ccw for h in p.interiors), k
            assert corners_only(p.exterior) and all(corners_only(h) for h in p.interiors), k
    return new


@pytest.mark.parametrize("transform", TRANSFORMS)
def test_polygons_room_with_a_hole(transform):
    lab = np.ones((5, 6), dtype=np.int32)
    lab[2, 2:4] = 0
    (g,) = assert_matches_rasterio(lab, transform=transform)
    assert g.geom_type == "Polygon" and len(g.interiors) == 1
    assert len(g.exterior.coords) == 5 and len(g.interiors[0].coords) == 5


@pytest.mark.parametrize("transform", TRANSFORMS)
def test_polygons_label_in_two_parts(transform):
    lab = np.array([[1, 0, 1],
                    [1, 2, 0]])
    g, _ = assert_matches_rasterio(lab, transform=transform)
    assert g.geom_type == "MultiPolygon" and len(g.geoms) == 2


@pytest.mark.parametrize("transform", TRANSFORMS)
def test_polygons_pinch_between_components(transform):
    # diagonal pixels of one label are not 4-connected: parts touching at a corner
    g1, g2 = assert_matches_rasterio([[1, 2], [2, 1]], transform=transform)
    assert len(g1.geoms) == 2 and len(g2.geoms) == 2
    assert g1.geoms[0].intersection(g1.geoms[1]).geom_type == "Point"
    g1, g2 = assert_matches_rasterio([[1, 0, 2], [0, 1, 0], [2, 0, 1]], transform=transform)
    assert len(g1.geoms) == 3 and len(g2.geoms) == 2
    checker = (np.add.outer(np.arange(6), np.arange(7)) % 2 + 1)
    g1, g2 = assert_matches_rasterio(checker, transform=transform)
    assert len(g1.geoms) == 21 and len(g2.geoms) == 21


@pytest.mark.parametrize("transform", TRANSFORMS)
def test_polygons_pinch_within_a_component(transform):
    # the diagonal pixels (0, 1) and (1, 0) are joined around the ring:
    # a shell and a hole touching at the pinch vertex
    (g,) = assert_matches_rasterio([[0, 1, 1],
                                    [1, 0, 1],
                                    [1, 1, 1]], transform=transform)
    assert g.geom_type == "Polygon" and len(g.interiors) == 1
    # two holes touching at a corner, empty or filled by other labels
    lab = np.ones((4, 4), dtype=np.int32)
    lab[1, 1] = lab[2, 2] = 0
    (g,) = assert_matches_rasterio(lab, transform=transform)
    assert len(g.interiors) == 2
    lab[1, 1], lab[2, 2] = 2, 3
    g, g2, g3 = assert_matches_rasterio(lab, transform=transform)
    assert len(g.interiors) == 2
    assert g2.area == pytest.approx(abs(transform.determinant))
    assert g3.area == pytest.approx(abs(transform.determinant))


@pytest.mark.parametrize("transform", TRANSFORMS)
def test_polygons_touching_the_image_edge_and_single_pixels(transform):
    (g,) = assert_matches_rasterio(np.ones((3, 4)), transform=transform)
    assert len(g.exterior.coords) == 5
    (g,) = assert_matches_rasterio([[1]], transform=transform)
    assert g.area == pytest.approx(abs(transform.determinant))
    lab = np.zeros((5, 5), dtype=np.int32)
    lab[0, :] = 1
    lab[:, 4] = 2
    lab[4, 0] = 3
    lab[2, 2] = 4
    assert_matches_rasterio(lab, transform=transform)


@pytest.mark.parametrize("transform", TRANSFORMS)
def test_polygons_ring_around_another_label(transform):
    lab = np.ones((7, 7), dtype=np.int32)
    lab[1:6, 1:6] = 2
    lab[3, 3] = 3
    lab[2, 4] = 0
    g1, g2, g3 = assert_matches_rasterio(lab, transform=transform)
    assert len(g1.interiors) == 1 and len(g2.interiors) == 2 and len(g3.interiors) == 0
    assert g1.interiors[0].equals(g2.exterior)


def test_polygons_missing_and_ignored_labels():
    g1, g2, g3 = vector._polygons(np.array([[1, 3], [-1, 5]]), 3, NORTH_UP)
    assert g2.is_empty and g1.area == g3.area == pytest.approx(0.125)
    assert vector._polygons(np.zeros((3, 3), dtype=np.int32), 2, NORTH_UP)[1].is_empty


@settings(max_examples=300, deadline=None)
@given(arrays(np.int32, st.tuples(st.integers(1, 12), st.integers(1, 12)),
              elements=st.integers(0, 3)),
       st.sampled_from(TRANSFORMS))
def test_polygons_match_rasterio_on_random_labels(lab, transform):
    assert_matches_rasterio(lab, 3, transform)


def test_polygons_match_rasterio_on_a_furnished_plan():
    plan = office_floor((300, 400), seed=5, pixel_size=0.05, furniture=1.0, pillars=0.5, noise=0.01)
    rooms = segment_rooms(plan.free)
    t = Affine(0.05, 0, 500000, 0, -0.05, 5300000)
    geoms = assert_matches_rasterio(rooms.labels, rooms.count, t)
    assert sum(len(p.interiors) for g in geoms for p in parts_of(g)) > 0
    assert sum(g.area for g in geoms) == pytest.approx(plan.free.sum() * 0.0025)
