"""Vector layers: listing, choosing and reading layers, and writing GeoPackage / Shapefile outputs.

:func:`write_layers` follows the GeoPackage update rule: writing a GeoPackage
that exists replaces only the layers (and attribute tables) written and keeps
every other layer, like ``ogr2ogr -update``.
"""

import math
import re
import warnings
from collections.abc import Mapping

from ..errors import ArgumentError, FormatError, OutputPathError
from .atomic import atomic_files, atomic_folder, atomic_path, write_errors
from .formats import existing_path
from .outputs import _ro_uri, _SHAPEFILE_SIDECARS, check_output_path, gpkg_contents, vector_driver


_LAYER_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_-]*$")
def list_layers(path, *, what="vector file"):
    """Layer names of a vector file (pyogrio when present, else fiona).

    A missing file raises :class:`InputFileError`, one GDAL cannot read
    :class:`FormatError` (``"cannot read {what} {path}: ..."``).
    """
    p = existing_path(path, what)
    try:
        try:
            import pyogrio
        except ImportError:
            import fiona
            return list(fiona.listlayers(str(p)))
        return [str(r[0]) for r in pyogrio.list_layers(str(p))]
    except Exception as exc:  # GDAL drivers raise many kinds
        raise FormatError(f"cannot read {what} {p}: {exc}") from None


def choose_layer(path, names, layer=None, *, preferred, what, option):
    """The layer to read from a file with the layers ``names``.

    ``layer`` when given (it must exist), else ``preferred`` when the file
    has it, else the only layer.

    Parameters
    ----------
    path : str or os.PathLike
        The file, for the messages.
    names : sequence of str
        Its layers (:func:`list_layers`).
    layer : str, optional
    preferred : str
    what, option : str
        What the layer is and how to choose it, for the messages (e.g.
        ``"room layer"``, ``"layer=... / --rooms-layer"``).

    Raises
    ------
    ArgumentError
        ``layer`` is not in the file, or the file has several layers and
        none is ``preferred``.

    Examples
    --------
    >>> choose_layer("x.gpkg", ["doors", "rooms"], preferred="rooms", what="room layer", option="layer=")
    'rooms'
    """
    if layer is not None:
        if layer not in names:
            raise ArgumentError(f"{path} has no layer {layer!r}; its layers are {', '.join(names)}")
        return layer
    if preferred in names:
        return preferred
    if len(names) == 1:
        return names[0]
    raise ArgumentError(f"{path} has the layers {', '.join(names)}; choose the {what} ({option})")


def read_vector(path, *, layer=None, what="vector layer"):
    """Read one layer of a vector file (any format GDAL reads).

    Parameters
    ----------
    path : str or os.PathLike
        GeoPackage, Shapefile, GeoJSON, CSV, ...
    layer : str, optional
        Layer of a multi-layer file (default: the first).
    what : str
        What the layer is, for the messages (e.g. ``"events"``).

    Returns
    -------
    geopandas.GeoDataFrame
        A table without geometry comes as a plain pandas DataFrame (with
        pyogrio; fiona gives a GeoDataFrame without geometries).  Which
        geometry types and fields are acceptable is for the caller to check.

    Raises
    ------
    InputFileError
        No such file.
    FormatError
        GDAL cannot read it, or it has no layer ``layer``:
        ``"cannot read {what} {path} (layer ...): ..."``.
    """
    p = existing_path(path, what)
    import geopandas as gpd  # heavy: only when a layer is read

    try:
        if layer is None:
            return gpd.read_file(p)
        return gpd.read_file(p, layer=layer)
    except Exception as exc:  # GDAL drivers raise many kinds
        raise FormatError(f"cannot read {what} {p}"
                          + (f" (layer {layer!r})" if layer else "") + f": {exc}") from None


def _check_layers(layers, driver, p):
    if not isinstance(layers, Mapping) or not layers:
        raise ArgumentError("layers must be a non-empty mapping of layer name -> GeoDataFrame")
    for key, gdf in layers.items():
        if not isinstance(key, str) or not _LAYER_NAME.match(key):
            raise ArgumentError(
                f"layer name {key!r} must be letters, digits, '_' or '-' (it may become a file name)"
            )
        if not (hasattr(gdf, "to_file") and hasattr(gdf, "geometry")):
            raise ArgumentError(f"layer {key!r} must be a geopandas.GeoDataFrame, got {type(gdf).__name__}")
        if driver == "ESRI Shapefile":
            geom = gdf.geometry.name
            for col in gdf.columns:
                if col == geom:
                    continue
                if len(str(col).encode("utf-8")) > 10:
                    raise OutputPathError(
                        f"field '{col}' of layer '{key}' is longer than the 10 characters a "
                        f"shapefile allows ({p}); rename it or write a .gpkg instead"
                    )


def _to_file(gdf, target, layer, driver):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*empty DataFrame.*", category=UserWarning)
        warnings.filterwarnings("ignore", message=".*'crs' was not provided.*", category=UserWarning)
        if driver == "GPKG":
            gdf.to_file(target, layer=layer, driver=driver)
        else:
            gdf.to_file(target, driver=driver)


def _check_tables(tables, descriptions, layers, driver, p):
    """Validated (tables, descriptions) of :func:`write_layers`, as dicts."""
    if not tables:
        if descriptions:
            raise ArgumentError("descriptions= describes tables; pass tables= too")
        return {}, {}
    if driver != "GPKG":
        raise OutputPathError(f"attribute tables need a GeoPackage: write {p} as a .gpkg file")
    if not isinstance(tables, Mapping):
        raise ArgumentError("tables must be a mapping of table name -> pandas.DataFrame")
    descriptions = {} if descriptions is None else descriptions
    if not isinstance(descriptions, Mapping) or not set(descriptions) <= set(tables):
        raise ArgumentError("descriptions must be a mapping of table name (one of tables) -> text")
    import pandas as pd

    for name, frame in tables.items():
        if not isinstance(name, str) or not _LAYER_NAME.match(name):
            raise ArgumentError(f"table name {name!r} must be letters, digits, '_' or '-'")
        if name in layers:
            raise ArgumentError(f"{name!r} is the name of a layer and of a table; rename one")
        if not isinstance(frame, pd.DataFrame) or any(
                c.__name__ == "GeoDataFrame" for c in type(frame).__mro__):
            raise ArgumentError(f"table {name!r} must be a pandas.DataFrame without geometry, "
                                f"got {type(frame).__name__}")
        bad = [c for c in frame.columns if not isinstance(c, str) or '"' in c or c.lower() == "fid"]
        if bad:
            raise ArgumentError(f"table {name!r} has the column(s) {', '.join(map(repr, bad))}; "
                                "column names must be text without '\"' and not 'fid'")
        if not isinstance(descriptions.get(name, ""), str):
            raise ArgumentError(f"the description of table {name!r} must be a str")
    return dict(tables), dict(descriptions)


def _write_attribute_table(gpkg, name, frame, description, p):
    """Add a non-spatial table to a GeoPackage (``data_type`` 'attributes')."""
    import sqlite3

    cols = list(frame.columns)
    types = {}
    for c in cols:
        kind = frame[c].dtype.kind
        types[c] = "INTEGER" if kind in "iub" else "REAL" if kind == "f" else "TEXT"
    rows = []
    for rec in frame.itertuples(index=False):
        row = []
        for v in rec:
            if v is None or (isinstance(v, float) and math.isnan(v)):
                row.append(None)
            elif hasattr(v, "item"):
                row.append(v.item())
            else:
                row.append(v)
        rows.append(row)
    con = sqlite3.connect(str(gpkg))
    try:
        defs = "".join(f', "{c}" {types[c]}' for c in cols)
        con.execute(f'CREATE TABLE "{name}" (fid INTEGER PRIMARY KEY AUTOINCREMENT{defs})')
        if cols:
            quoted = ", ".join(f'"{c}"' for c in cols)
            marks = ", ".join("?" for _ in cols)
            con.executemany(f'INSERT INTO "{name}" ({quoted}) VALUES ({marks})', rows)
        con.execute("INSERT INTO gpkg_contents (table_name, data_type, identifier, description, "
                    "last_change) VALUES (?, 'attributes', ?, ?, strftime('%Y-%m-%dT%H:%M:%fZ','now'))",
                    (name, name, description))
        con.commit()
    except sqlite3.Error as exc:
        raise ArgumentError(f"cannot write the table {name!r} to {p}: {exc}") from None
    finally:
        con.close()


def write_layers(path, layers, *, tables=None, descriptions=None, update=True):
    """Write vector layers to a GeoPackage or shapefiles, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        * ``x.gpkg``: one file with one layer per key.  In an existing
          GeoPackage only these layers (and tables) are replaced; every
          other layer is kept (like ``ogr2ogr -update``).
        * a folder (existing, or new without suffix whose parent exists):
          one ``<key>.shp`` set per key.
        * ``x.shp``: one ``x_<key>.shp`` set per key, beside it.
    layers : Mapping[str, geopandas.GeoDataFrame]
        Layer name -> data.  Names are letters, digits, ``_`` and ``-``.
    tables : Mapping[str, pandas.DataFrame], optional
        GeoPackage only: attribute tables (no geometry; ``data_type``
        ``attributes``) written beside the layers.  Integer and boolean
        columns become INTEGER, float REAL, anything else TEXT; NaN and
        None become NULL.
    descriptions : Mapping[str, str], optional
        Description of each table in the GeoPackage's contents.
    update : bool, default True
        GeoPackage: keep the other layers of an existing file (an existing
        ``.gpkg`` that is not a GeoPackage is refused).  ``False`` replaces
        the file as a whole: only for files the caller made itself (e.g. a
        batch's own per-plan outputs, also when found broken).

    Returns
    -------
    list of pathlib.Path
        ``[x.gpkg]`` or the ``.shp`` files, in the order of ``layers``.

    Raises
    ------
    OutputPathError
        Bad path, (shapefile) a field name longer than 10 bytes, or tables
        for shapefiles.
    ArgumentError
        Empty mapping, bad layer or table name or value.

    Notes
    -----
    Everything is written into a hidden temporary folder first and moved
    into place only when all layers succeeded (inside :func:`output_set`,
    when the whole set succeeded); stale sidecars (``.prj``, ``.cpg``,
    spatial indexes) of rewritten shapefiles are removed.  A folder is
    replaced as a unit: the new set and the other entries of the old folder
    (hard links) go into a sibling folder that is swapped in by one rename.
    An existing GeoPackage is first copied (only when it has layers that
    are not rewritten), so the old file stays whole until the new one
    replaces it.
    """
    p = check_output_path(path, "vector")
    driver = vector_driver(p)
    _check_layers(layers, driver, p)
    tables, descriptions = _check_tables(tables, descriptions, layers, driver, p)
    if driver == "GPKG":
        existing = gpkg_contents(p) if update else {}
        kept = set(existing) - set(layers) - set(tables)
        with atomic_path(p) as tmp:
            if kept:
                _copy_gpkg(p, tmp, existing, replace=set(layers) | set(tables), tables=tables)
            for key, gdf in layers.items():
                _to_file(gdf, tmp, key, driver)
            for name, frame in tables.items():
                _write_attribute_table(tmp, name, frame, descriptions.get(name, ""), p)
        return [p]
    folder, names = _shapefile_names(p, layers)
    stale = [f"{stem}{sfx}" for stem in names.values() for sfx in _SHAPEFILE_SIDECARS]
    unit = atomic_files(folder, stale_names=stale) if p.suffix.lower() == ".shp" else \
        atomic_folder(folder, stale_names=stale)
    with unit as tmpdir:
        for key, gdf in layers.items():
            _to_file(gdf, tmpdir / f"{names[key]}.shp", key, driver)
    return [folder / f"{names[key]}.shp" for key in layers]


def _shapefile_names(p, layers):
    """(folder, {layer: file stem}) of a shapefile output ``p`` (a folder or ``x.shp``)."""
    if p.suffix.lower() == ".shp":
        return p.parent, {key: f"{p.stem}_{key}" for key in layers}
    return p, {key: key for key in layers}


def _copy_gpkg(p, tmp, existing, *, replace, tables):
    """Copy GeoPackage ``p`` to ``tmp`` (a consistent snapshot) for its layers to be replaced.

    Attribute tables named in ``replace`` are dropped from the copy; feature
    layers are replaced by the driver when written again.
    """
    import sqlite3

    clash = sorted(n for n in tables if existing.get(n) == "features")
    if clash:
        raise OutputPathError(f"{p} holds a feature layer {clash[0]!r}, which this would replace "
                              "by a table; write to another GeoPackage")
    with write_errors(p):
        src = sqlite3.connect(_ro_uri(p), uri=True)
        dst = sqlite3.connect(str(tmp))
        try:
            src.backup(dst)
            for name in sorted(replace):
                if existing.get(name) == "attributes":
                    dst.execute(f'DROP TABLE IF EXISTS "{name}"')
                    dst.execute("DELETE FROM gpkg_contents WHERE table_name = ?", (name,))
            dst.commit()
        finally:
            src.close()
            dst.close()
