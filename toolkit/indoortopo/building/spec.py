"""Building files: what the keys of a building spec and of connector records mean (:func:`load_building`, :func:`validate_building`, :func:`read_connectors`).

The files themselves are read by :mod:`indoortopo.io.building_spec`.
"""

from pathlib import Path

import numpy as np

from ..errors import ArgumentError, FloorplanError, FormatError, InputFileError
from ..io import (
    Floorplan,
    frame_records,
    geographic_problem as _geographic_problem,
    inline_connector_records,
    read_building_spec,
    read_connector_records,
    read_floorplan_any_crs as _read_floorplan,
    spec_number,
)
from .model import (
    _crs_name,
    _same_crs,
    Building,
    Connector,
    DEFAULT_STOREY,
    DEFAULT_WALKING_SPEED,
    Floor,
    Problem,
)


def _floors_list(value):
    """Floor ids from a list, ``"F1,F2"``, ``"F1;F2"`` or list-like text (``'["F1", "F2"]'``)."""
    if isinstance(value, str):
        parts = value.strip().strip("[](){}").replace(";", ",").split(",")
        return [s.strip().strip("'\"").strip() for s in parts if s.strip().strip("'\"").strip()]
    if isinstance(value, (list, tuple, np.ndarray)):
        return [str(v) for v in value]
    if value is None:
        return []
    return [str(value)]


def _bool(value, where):
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in ("true", "yes", "1", "false", "no", "0"):
        return value.strip().lower() in ("true", "yes", "1")
    raise FormatError(f"{where}: step_free must be true or false, got {value!r}")


def _records_to_connectors(records, where):
    """Group feature records (props, geometry) by id into Connectors."""
    groups = {}
    for i, (props, geom) in enumerate(records):
        cid = props.get("id")
        if cid is None or str(cid).strip() == "":
            raise FormatError(f"{where}: feature {i + 1} has no 'id'")
        groups.setdefault(str(cid), []).append((props, geom))
    out = []
    for cid, items in groups.items():
        merged = {}
        for pr, _ in items:
            for k, v in pr.items():
                if v is not None and k not in merged:
                    merged[k] = v
        props = merged
        geometry, per_floor = None, {}
        for pr, g in items:
            if g is None or g.is_empty:
                raise FormatError(f"{where}: connector {cid!r} has a feature without geometry")
            if g.geom_type == "MultiPoint" and len(g.geoms) == 1:
                g = g.geoms[0]
            if g.geom_type == "MultiPolygon" and len(g.geoms) == 1:
                g = g.geoms[0]
            if g.geom_type not in ("Point", "Polygon"):
                raise FormatError(f"{where}: connector {cid!r} is a {g.geom_type}; use a point or a polygon")
            fl = pr.get("floor")
            if fl is None or str(fl) == "":
                if geometry is not None:
                    raise FormatError(f"{where}: connector {cid!r} has several features without a "
                                      "'floor'; give each feature the floor it is drawn on")
                geometry = g
            else:
                per_floor[str(fl)] = g
        cost = props.get("cost")
        cost = None if cost is None or cost == "" else spec_number(cost, "cost", f"{where}: connector {cid!r}")
        unit = str(props.get("cost_unit") or "m").strip().lower()
        unit = {"metres": "m", "meters": "m", "seconds": "s", "sec": "s"}.get(unit, unit)
        try:
            out.append(Connector(
                id=cid, kind=str(props.get("kind", "")).strip().lower(),
                floors=_floors_list(props.get("floors")), geometry=geometry, cost=cost,
                cost_unit=unit, step_free=_bool(props.get("step_free"), f"{where}: connector {cid!r}"),
                per_floor=per_floor))
        except ArgumentError as exc:
            raise FormatError(f"{where}: {exc}") from None
    return out


def read_connectors(path):
    """Connectors from a vector file (GeoJSON read directly; other formats through geopandas).

    Returns
    -------
    list of Connector
    """
    p, records = read_connector_records(path)
    return _records_to_connectors(records, str(p))


def connectors_from_frame(frame, *, where="connector layer"):
    """Connectors from a GeoDataFrame (columns as in a connector file; ``floors`` comma text or list).

    Returns
    -------
    list of Connector
    """
    return _records_to_connectors(frame_records(frame), where)


_READ_KEYS = ("band", "free_threshold", "invert", "pixel_size")


def _floor_crs(plan, value, opts):
    """``plan`` with the CRS of a floor's ``crs`` key (FormatError if it cannot have it)."""
    from rasterio.crs import CRS
    from rasterio.errors import CRSError
    key = f"'crs: {value}'"
    wkt = None
    if isinstance(value, (str, int)) and not isinstance(value, bool) and str(value).strip():
        try:
            wkt = CRS.from_user_input(value).to_wkt() or None
        except (CRSError, TypeError, ValueError):
            wkt = None
    if wkt is None:
        raise FormatError(f"{key} is not a coordinate reference system; give 'EPSG:nnnn' or WKT")
    name = _crs_name(wkt)
    if plan.crs is not None:
        if _same_crs(plan.crs, wkt):
            return plan
        raise FormatError(f"{key} contradicts the raster's own CRS, {_crs_name(plan.crs)}; remove the "
                          "key (a floor in another CRS than the first floor's is reprojected onto its grid) "
                          "or fix the raster's CRS")
    if "pixel_size" in opts:
        raise FormatError(f"{key} cannot be combined with pixel_size: pixel_size gives a local frame with "
                          f"its origin at (0, 0), not map coordinates in {name}; georeference the raster with "
                          "a world file instead")
    if plan.transform.is_identity:
        raise FormatError(f"{key}: the raster has no georeferencing (pixel units), so it has no map "
                          f"coordinates in {name}; add a world file beside it (or georeference it, e.g. with "
                          "the QGIS Georeferencer)")
    return Floorplan(plan.free, plan.transform, wkt, f"{plan.source}, crs {name} from the building file")


def _parse(path):
    """(Building or None, problems); raises only when the file itself is unreadable."""
    p, spec = read_building_spec(path)
    base = p.parent
    problems = []
    floors_spec = spec.get("floors")
    if not isinstance(floors_spec, list) or not floors_spec:
        raise FormatError(f"{p}: 'floors' must be a non-empty list of floors (id, level, elevation, raster)")
    floors = []
    for i, fs in enumerate(floors_spec):
        if not isinstance(fs, dict):
            raise FormatError(f"{p}: floor {i + 1} must be a mapping with id and raster")
        fid = str(fs.get("id", f"F{i}"))
        where = f"floor {fid}"
        raster = fs.get("raster")
        if not raster:
            problems.append(Problem("error", where, "has no 'raster'"))
            continue
        rp = Path(str(raster)).expanduser()
        rp = rp if rp.is_absolute() else base / rp
        if not rp.exists():
            problems.append(Problem("error", where, f"raster {str(rp)!r} does not exist; fix the path "
                                    "(relative paths are relative to the building file)"))
            continue
        opts = {k: fs[k] for k in _READ_KEYS if fs.get(k) is not None}
        try:
            plan = _read_floorplan(rp, band=opts.get("band"), free_threshold=opts.get("free_threshold"),
                                   invert=opts.get("invert", False), pixel_size=opts.get("pixel_size"),
                                   geographic_ok=True)
        except Exception as exc:  # every reading error becomes a problem
            problems.append(Problem("error", where, f"cannot read {rp}: {exc}"))
            continue
        if fs.get("crs") is not None:
            try:
                plan = _floor_crs(plan, fs["crs"], opts)
            except FormatError as exc:
                problems.append(Problem("error", where, f"raster {rp.name}: {exc}"))
                continue
        geographic = None if floors else _geographic_problem(plan, f"raster {rp}")
        if geographic:  # the first floor sets the building's grid; later ones are reprojected onto it
            problems.append(Problem("error", where, f"{geographic} (the first floor sets the building's "
                                    "grid; later floors in another CRS are reprojected onto it)"))
            continue
        try:
            level = spec_number(fs.get("level", i), "level", f"{p}: floor {fid}", integer=True)
            elev = fs.get("elevation")
            elev = DEFAULT_STOREY * level if elev is None else spec_number(elev, "elevation", f"{p}: floor {fid}")
            floors.append(Floor(fid, level, float(elev), plan))
        except (ArgumentError, FormatError, TypeError, ValueError) as exc:
            problems.append(Problem("error", where, str(exc)))
    ids = [str(fs.get("id", f"F{i}")) for i, fs in enumerate(floors_spec) if isinstance(fs, dict)]
    for d in sorted({x for x in ids if ids.count(x) > 1}):
        problems.append(Problem("error", f"floor {d}", "the id is used twice; floor ids must be unique"))
    conn_spec = spec.get("connectors", [])
    connectors = []
    try:
        if isinstance(conn_spec, str):
            cp = Path(conn_spec).expanduser()
            cp = cp if cp.is_absolute() else base / cp
            connectors = read_connectors(cp)
        elif isinstance(conn_spec, list):
            connectors = _records_to_connectors(inline_connector_records(conn_spec, str(p)), str(p))
        elif conn_spec is not None:
            raise FormatError(f"{p}: 'connectors' must be a file path or a list")
    except (FormatError, InputFileError) as exc:
        problems.append(Problem("error", "connectors", str(exc)))
    building = None
    if floors and not any(pr.where.startswith("floor") and pr.severity == "error" and "twice" in pr.message
                          for pr in problems):
        try:
            building = Building(floors, connectors, name=spec.get("name", p.stem),
                                walking_speed=spec_number(spec.get("walking_speed", DEFAULT_WALKING_SPEED),
                                                      "walking_speed", str(p)),
                                source=str(p))
            problems.extend(Problem("info", f"floor {f.id}", f.reprojected)
                            for f in building.floors if f.reprojected)
            # a floor left out for its own error (missing raster...) is not "unknown" to
            # the connectors that serve it: that error is already listed
            skipped = set(ids) - {f.id for f in floors}
            problems.extend(pr for pr in building.problems()
                            if not any(pr.message.startswith(f"serves floor {f!r}, which is not")
                                       for f in skipped))
        except (ArgumentError, FloorplanError, FormatError) as exc:
            problems.append(Problem("error", "building", str(exc)))
    return building, problems


def validate_building(path):
    """Check a building file; list of :class:`Problem` (empty when all is well).

    Reports missing or unreadable rasters, floors that cannot be aligned,
    malformed connectors, connectors in a wall, serving unknown floors or
    drawn on a floor they do not serve, and floors no connector reaches.
    Floors reprojected onto the first floor's grid are listed as ``info``
    (and as a warning if some of their walkable area was cut off).

    Raises
    ------
    InputFileError, FormatError
        Only when the building file itself is missing or unreadable.
    """
    return _parse(path)[1]


def load_building(path):
    """Read a building file (see the module docstring).

    Returns
    -------
    Building

    Raises
    ------
    FormatError
        The file has errors (all are listed; ``indoortopo building validate``
        shows them too).  Warnings (a floor without connectors) and info (a
        floor reprojected) do not raise.
    """
    building, problems = _parse(path)
    errors = [pr for pr in problems if pr.severity == "error"]
    if errors or building is None:
        raise FormatError(f"building file {path} has {len(errors)} error(s):\n  "
                          + "\n  ".join(str(e) for e in errors))
    return building
