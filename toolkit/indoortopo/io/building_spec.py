"""Building files as a format: the YAML/JSON building spec and connector layers, read into plain records.

:func:`read_building_spec` reads a building file into its mapping;
:func:`read_connector_records` reads a connector layer (GeoJSON with the
standard library, other formats through geopandas) and
:func:`inline_connector_records` the connectors written in the building file
itself, both as ``(properties, geometry)`` records; :func:`frame_records` does
the same for a GeoDataFrame.  What the keys mean (floors, connector kinds,
costs) is :mod:`indoortopo.building`'s.
"""

import math
from pathlib import Path

from shapely.geometry import Point, Polygon, shape

from ..errors import FormatError, InputFileError
from .formats import finite_number, parse_json_file, read_yaml, short_repr


def read_building_spec(path):
    """``(path, mapping)`` of a ``.yaml``/``.yml``/``.json`` building file.

    Raises
    ------
    InputFileError
        No such file.
    FormatError
        Another suffix, unreadable, or not a mapping.
    """
    p = Path(path).expanduser()
    if not p.is_file():
        raise InputFileError(f"building file {str(p)!r} does not exist; give the path of a .yaml or "
                             ".json building file")
    if p.suffix.lower() in (".yaml", ".yml"):
        spec = read_yaml(p, what="building file")
    elif p.suffix.lower() == ".json":
        spec = parse_json_file(p)
    else:
        raise FormatError(f"{p}: a building file must end in .yaml, .yml or .json")
    if not isinstance(spec, dict):
        raise FormatError(f"{p}: the building file must be a mapping with 'floors' and 'connectors'")
    return p, spec


def spec_number(value, key, where, *, integer=False):
    """A finite number of the building file (text such as ``"3.0"`` accepted), else FormatError."""
    if isinstance(value, str):
        try:
            value = int(value) if integer and value.strip().lstrip("+-").isdigit() else float(value)
        except ValueError:
            pass
    return finite_number(value, key, where, integer=integer)


def frame_records(frame):
    """``[(properties, geometry)]`` of a GeoDataFrame's rows (NaN properties as None)."""
    gname = frame.geometry.name
    cols = [c for c in frame.columns if c != gname]
    records = []
    for _, row in frame.iterrows():
        props = {}
        for c in cols:
            v = row[c]
            if isinstance(v, float) and math.isnan(v):
                v = None
            props[c] = v
        records.append((props, row[gname]))
    return records


def read_connector_records(path):
    """``(path, [(properties, geometry)])`` of a connector layer: GeoJSON directly, else through geopandas.

    Raises
    ------
    InputFileError
        No such file.
    FormatError
        Not a GeoJSON FeatureCollection, or unreadable.
    """
    p = Path(path).expanduser()
    if not p.is_file():
        raise InputFileError(f"connector layer {str(p)!r} does not exist")
    records = []
    if p.suffix.lower() in (".geojson", ".json"):
        data = parse_json_file(p, kind="GeoJSON")
        feats = data.get("features") if isinstance(data, dict) else None
        if feats is None:
            raise FormatError(f"{p}: expected a GeoJSON FeatureCollection")
        for f in feats:
            g = f.get("geometry")
            records.append((dict(f.get("properties") or {}), shape(g) if g else None))
        return p, records
    import geopandas as gpd  # lazy: geopandas is slow to import; GeoJSON layers do without it
    try:
        gdf = gpd.read_file(p)
    except Exception as exc:
        raise FormatError(f"cannot read connector layer {p}: {exc}") from None
    return p, frame_records(gdf)


def inline_connector_records(items, where):
    """``[(properties, geometry)]`` of the connectors listed in a building file (``x``/``y`` or ``polygon``)."""
    records = []
    for i, it in enumerate(items):
        if not isinstance(it, dict):
            raise FormatError(f"{where}: connector {i + 1} must be a mapping")
        name = f"{where}: connector {short_repr(it.get('id', i + 1))}"
        if "polygon" in it:
            ring = it["polygon"]
            if not isinstance(ring, list) or not all(isinstance(v, list) and len(v) == 2 for v in ring):
                raise FormatError(f"{name}: 'polygon' must be a list of [x, y] pairs, got {short_repr(ring)}")
            g = Polygon([(spec_number(x, "polygon x", name), spec_number(y, "polygon y", name)) for x, y in ring])
        elif "x" in it and "y" in it:
            g = Point(spec_number(it["x"], "x", name), spec_number(it["y"], "y", name))
        else:
            raise FormatError(f"{name} needs x and y, or polygon")
        records.append(({k: v for k, v in it.items() if k not in ("x", "y", "polygon")}, g))
    return records
