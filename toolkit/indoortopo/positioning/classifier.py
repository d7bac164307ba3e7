"""Room-level Wi-Fi positioning: fingerprints, labels, training, models, prediction.

The scikit-learn part of :mod:`indoortopo.positioning` (which re-exports every
public name here and loads this module on first use).
The workflow (fingerprints, labels, grouped cross-validation, baselines,
prediction, saved models) is described in :mod:`indoortopo.positioning`.

Examples
--------
>>> import numpy as np, pandas as pd, geopandas as gpd
>>> from shapely.geometry import box
>>> rooms = rooms_layer(gpd.GeoDataFrame({"room_id": [1, 2]},
...                     geometry=[box(0, 0, 4, 4), box(4, 0, 8, 4)]), adjacency=[(1, 2)])
>>> table = pd.DataFrame({"x": [1, 2, 3, 5, 6, 7, 9], "y": [1, 2, 3, 1, 2, 3, 1],
...                       "track": [1, 2, 3, 1, 2, 3, 3],
...                       "ap_1": [-40, -42, -45, -80, -82, 100, -90],
...                       "ap_2": [-85, 100, -80, -41, -44, -46, -50]})
>>> fp = fingerprints_from_frame(table)
>>> fp.access_points, int(np.isnan(fp.rssi).sum())
(('ap_1', 'ap_2'), 2)
>>> import warnings
>>> with warnings.catch_warnings(record=True) as caught:
...     warnings.simplefilter("always")
...     lab = label_fingerprints(fp, rooms)
>>> lab.room.tolist(), lab.outside.ids.tolist(), caught[0].category.__name__
([1, 1, 1, 2, 2, 2], [6], 'OutsideRoomsWarning')
>>> result = train_room_classifier(lab, rooms, n_splits=3, baselines=False)
>>> result.scores.accuracy
1.0
>>> pred = result.model.predict(fingerprints_from_frame(table.drop(columns=["x", "y"])))
>>> pred.room.tolist()
[1, 1, 1, 2, 2, 2, 2]
"""

import datetime
import math
import os
import platform
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd
import geopandas as gpd
from shapely.geometry import Point

from .. import __version__ as _indoortopo_version
from .. import io
from .._validate import Progress, choice, coord
from ..errors import ArgumentError, FormatError
from ._features import CLASSIFIER_NAMES, CLASSIFIERS, SCALINGS, RSSIFeatures, check_classifier, make_pipeline

from . import __all__  # noqa: E402,F401  (the package's public names: every one is defined here)

#: How cross-validation groups samples: ``"track"`` (survey track field),
#: ``"cluster"`` (k-means clusters of the positions) or ``"none"`` (plain,
#: shuffled k-fold: optimistic, neighbouring samples leak into the test fold).
from ._names import CV_GROUPS  # noqa: E402

#: Tag of the dictionary stored in a ``.joblib`` model file.
from . import MODEL_FORMAT  # noqa: E402  (one tag, defined where it is light)

_AP_PATTERN = re.compile(r"^(?:w?ap[_\-]?\w*|([0-9a-f]{2}[:\-]){5}[0-9a-f]{2})$", re.IGNORECASE)


class AccessPointMismatchError(ArgumentError):
    """Fingerprints do not have the access points a model was trained on."""


class OutsideRoomsWarning(UserWarning):
    """Some fingerprints lie outside every room and were left out of training."""


def _readonly(a):
    a = np.asarray(a)
    a.flags.writeable = False
    return a


# ---------------------------------------------------------------------------
# Fingerprints
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Fingerprints:
    """Wi-Fi fingerprints: RSSI of every access point at every survey point.

    Attributes
    ----------
    rssi : ndarray of float64, shape (n, m)
        Signal strength in dBm; NaN = access point not heard.
    access_points : tuple of str, length m
        Access point ids (field names in wide tables).
    ids : ndarray, shape (n,)
        Fingerprint ids (the id field, or 0..n-1).
    xy : ndarray of float64, shape (n, 2), or None
        Survey positions in map units (None: unlabelled, e.g. from a phone).
    crs : str or None
        CRS of ``xy`` (WKT), None if unknown (taken to be the rooms' CRS).
    track : ndarray, shape (n,), or None
        Survey track of each point (groups for cross-validation).
    floor : ndarray, shape (n,), or None
        Floor of each point.
    attributes : pandas.DataFrame
        The other fields of the input, row-aligned.
    source : str
        Where the fingerprints came from.
    """

    rssi: np.ndarray
    access_points: tuple
    ids: np.ndarray
    xy: "np.ndarray | None" = None
    crs: "str | None" = None
    track: "np.ndarray | None" = None
    floor: "np.ndarray | None" = None
    attributes: pd.DataFrame = field(default_factory=pd.DataFrame)
    source: str = "<in memory>"

    def __post_init__(self):
        rssi = np.asarray(self.rssi, dtype=float)
        if rssi.ndim != 2:
            raise ArgumentError(f"Fingerprints.rssi must be (points, access points), got shape {rssi.shape}")
        n, m = rssi.shape
        aps = tuple(str(a) for a in self.access_points)
        if len(aps) != m or len(set(aps)) != m:
            raise ArgumentError(f"Fingerprints.access_points must be {m} distinct ids, got {len(aps)} "
                                f"({len(set(aps))} distinct)")
        object.__setattr__(self, "rssi", _readonly(rssi))
        object.__setattr__(self, "access_points", aps)
        for name in ("ids", "track", "floor"):
            v = getattr(self, name)
            if v is not None:
                v = np.asarray(v)
                if v.shape != (n,):
                    raise ArgumentError(f"Fingerprints.{name} must have shape ({n},), got {v.shape}")
                object.__setattr__(self, name, _readonly(v))
        if self.xy is not None:
            xy = np.asarray(self.xy, dtype=float)
            if xy.shape != (n, 2):
                raise ArgumentError(f"Fingerprints.xy must have shape ({n}, 2), got {xy.shape}")
            object.__setattr__(self, "xy", _readonly(xy))
        attrs = self.attributes if isinstance(self.attributes, pd.DataFrame) else pd.DataFrame(self.attributes)
        if len(attrs.columns) and len(attrs) != n:
            raise ArgumentError(f"Fingerprints.attributes must have {n} rows, got {len(attrs)}")
        object.__setattr__(self, "attributes", attrs.reset_index(drop=True))

    def __len__(self):
        return self.rssi.shape[0]

    def __repr__(self):
        return (f"Fingerprints({len(self)} points, {len(self.access_points)} access points, "
                f"{'positions' if self.xy is not None else 'no positions'}, "
                f"{'tracks' if self.track is not None else 'no tracks'}, source={self.source!r})")

    def subset(self, index):
        """The fingerprints ``index`` (bool mask or integer positions) as a new object."""
        idx = np.asarray(index)
        if idx.dtype == bool:
            idx = np.flatnonzero(idx)
        pick = (lambda v: None if v is None else np.asarray(v)[idx])
        attrs = self.attributes.iloc[idx] if len(self.attributes.columns) else pd.DataFrame()
        return replace(self, rssi=self.rssi[idx], ids=self.ids[idx], xy=pick(self.xy),
                       track=pick(self.track), floor=pick(self.floor), attributes=attrs)

    def frame(self, *, missing=100):
        """The fingerprints as a wide (Geo)DataFrame, not-heard values as ``missing``.

        ``missing=None`` writes NULL.  With positions the result is a point
        GeoDataFrame in ``crs``.
        """
        cols = {"fp_id": self.ids}
        if self.track is not None:
            cols["track"] = self.track
        if self.floor is not None:
            cols["floor"] = self.floor
        df = pd.DataFrame(cols)
        for c in self.attributes.columns:
            if c not in df.columns:
                df[c] = self.attributes[c].to_numpy()
        heard = ~np.isnan(self.rssi)
        for j, ap in enumerate(self.access_points):
            v = self.rssi[:, j]
            if missing is None:
                df[ap] = v
            elif np.all(v[heard[:, j]] == np.round(v[heard[:, j]])) and float(missing).is_integer():
                df[ap] = np.where(heard[:, j], v, missing).astype(np.int64)
            else:
                df[ap] = np.where(heard[:, j], v, missing)
        if self.xy is None:
            return df
        return gpd.GeoDataFrame(df, geometry=[Point(p) for p in self.xy], crs=self.crs)


def _find_column(frame, name, what, required=False):
    if name is None:
        return None
    if name in frame.columns:
        return name
    low = {str(c).lower(): c for c in frame.columns}
    if str(name).lower() in low:
        return low[str(name).lower()]
    if required:
        raise FormatError(f"the fingerprints have no {what} field {name!r}; their fields are "
                          f"{', '.join(map(str, frame.columns))}")
    return None


def _crs_wkt(crs):
    if crs is None:
        return None
    from pyproj import CRS
    try:
        return CRS.from_user_input(crs).to_wkt()
    except Exception as exc:
        raise ArgumentError(f"crs={crs!r} is not a CRS pyproj understands: {exc}") from None


def _missing_values(missing):
    if missing is None:
        return ()
    if isinstance(missing, (int, float, np.integer, np.floating)) and not isinstance(missing, bool):
        return (float(missing),)
    try:
        vals = tuple(float(v) for v in missing)
    except (TypeError, ValueError):
        raise ArgumentError(f"missing must be a number, a list of numbers or None, got {missing!r}") from None
    return vals


def _rssi_matrix(frame, fields, sentinels, what):
    out = np.empty((len(frame), len(fields)), dtype=float)
    for j, f in enumerate(fields):
        col = frame[f]
        v = pd.to_numeric(col, errors="coerce").to_numpy(dtype=float)
        bad = np.isnan(v) & col.notna().to_numpy()
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise FormatError(f"field {f!r} of the {what} has a non-numeric value {col.iloc[i]!r} "
                              f"(row {i + 1}); RSSI fields must hold dBm numbers")
        for s in sentinels:
            v[v == s] = np.nan
        pos = v > 0
        if pos.any():
            i = int(np.flatnonzero(pos)[0])
            raise FormatError(
                f"field {f!r} of the {what} has the value {v[i]:g} (row {i + 1}), which is not an "
                f"RSSI in dBm (those are <= 0); if it means 'not heard', give missing={v[i]:g} "
                "(--missing)")
        out[:, j] = v
    return out


def fingerprints_from_frame(frame, *, format="auto", ap_fields=None, ap_prefix=None, missing=100,
                            id_field=None, track_field="track", floor_field="floor", floor=None,
                            x_field="x", y_field="y", crs=None, point_field="point", ap_field="ap",
                            rssi_field="rssi", source="<in memory>"):
    """Fingerprints from a (Geo)DataFrame in wide or long format.

    Parameters
    ----------
    frame : pandas.DataFrame or geopandas.GeoDataFrame
        *Wide*: one row per survey point, one field per access point.
        *Long*: one row per (point, access point) with ``point_field``,
        ``ap_field`` and ``rssi_field``; point fields (position, track,
        floor) are taken from the first row of each point.  Positions come
        from point geometries, else from ``x_field``/``y_field`` (optional:
        unlabelled fingerprints need none).
    format : {"auto", "wide", "long"}
        ``auto`` is long when the frame has ``ap_field`` and ``rssi_field``.
    ap_fields : list of str, optional
        The access point fields (wide).  Default: the fields starting with
        ``ap_prefix``, or else fields named like access points (``ap_1``,
        ``AP12``, ``WAP001``, MAC addresses).
    missing : float or list of float or None
        Value(s) meaning "not heard" (100 in UJIIndoorLoc; NULL always does).
        Other positive values are refused.
    id_field, track_field, floor_field : str, optional
        Fields with the point id (default ``fp_id`` or ``id`` when present),
        the survey track and the floor.  Missing fields are fine.
    floor : optional
        Keep only the points of this floor.
    crs : optional
        CRS of the positions (default: the GeoDataFrame's, else unknown).

    Returns
    -------
    Fingerprints
    """
    choice(format, ("auto", "wide", "long"), "format")
    if not isinstance(frame, pd.DataFrame):
        raise ArgumentError(f"frame must be a pandas DataFrame, got {type(frame).__name__}")
    if len(frame) == 0:
        raise FormatError(f"the fingerprints ({source}) have no rows")
    sentinels = _missing_values(missing)
    frame = frame.reset_index(drop=True)
    geo = isinstance(frame, gpd.GeoDataFrame) and frame.geometry.name in frame.columns
    geom_col = frame.geometry.name if geo else None
    if geo and frame.geometry.notna().any():
        gcrs = frame.crs.to_wkt() if frame.crs is not None else None
    else:
        geo, gcrs = False, None
    crs = _crs_wkt(crs) if crs is not None else gcrs
    what = f"fingerprints ({source})"
    apc, rsc = _find_column(frame, ap_field, "access point"), _find_column(frame, rssi_field, "RSSI")
    long = format == "long" or (format == "auto" and apc is not None and rsc is not None)
    if long:
        ptc = _find_column(frame, point_field, "point id", required=True)
        _find_column(frame, ap_field, "access point", required=True)
        _find_column(frame, rssi_field, "RSSI", required=True)
        rssi_long = _rssi_matrix(frame, [rsc], sentinels, what)[:, 0]
        codes, uniq = pd.factorize(frame[ptc], sort=False)
        if (codes < 0).any():
            raise FormatError(f"the {what} have rows without a point id ({ptc!r})")
        aps = sorted({str(a) for a in frame[apc].dropna()})
        if not aps:
            raise FormatError(f"the {what} name no access point in field {apc!r}")
        ap_idx = {a: j for j, a in enumerate(aps)}
        col = np.array([ap_idx.get(str(a), -1) for a in frame[apc]])
        rssi = np.full((len(uniq), len(aps)), np.nan)
        ok = (col >= 0) & ~np.isnan(rssi_long)
        # duplicate (point, access point) rows: the strongest reading counts
        order = np.argsort(rssi_long[ok], kind="stable")
        rssi[codes[ok][order], col[ok][order]] = rssi_long[ok][order]
        first = pd.Series(np.arange(len(frame))).groupby(codes).first().to_numpy()
        points = frame.iloc[first].reset_index(drop=True)
        ids = np.asarray(uniq)
        used = {ptc, apc, rsc}
    else:
        points = frame
        if ap_fields is not None:
            if isinstance(ap_fields, str):
                ap_fields = [ap_fields]
            fields = [_find_column(frame, f, "access point", required=True) for f in ap_fields]
        elif ap_prefix:
            fields = [c for c in frame.columns if c != geom_col and str(c).lower().startswith(ap_prefix.lower())]
            if not fields:
                raise FormatError(f"no field of the {what} starts with {ap_prefix!r}; the fields are "
                                  f"{', '.join(map(str, frame.columns))}")
        else:
            fields = [c for c in frame.columns if c != geom_col and _AP_PATTERN.match(str(c))
                      and str(c).lower() not in ("ap", "ap_id")]
            if not fields:
                raise FormatError(
                    f"cannot tell which fields of the {what} are access points (none is named like "
                    f"ap_1, AP12, WAP001 or a MAC address); the fields are "
                    f"{', '.join(map(str, frame.columns))}: give ap_prefix=... (--ap-prefix) or "
                    "ap_fields=[...]")
        rssi = _rssi_matrix(frame, fields, sentinels, what)
        aps = [str(f) for f in fields]
        idc = _find_column(frame, id_field, "id", required=id_field is not None)
        if idc is None:
            idc = _find_column(frame, "fp_id", "id") or _find_column(frame, "id", "id")
        ids = frame[idc].to_numpy() if idc is not None else np.arange(len(frame))
        used = set(fields) | ({idc} if idc is not None else set())
    xy = None
    if geo:
        g = points.geometry
        if g.isna().any() or (~g.geom_type.isin(["Point"])).any():
            bad = g[g.isna() | ~g.geom_type.isin(["Point"])]
            raise FormatError(f"the {what} must be points; row {int(bad.index[0]) + 1} has "
                              f"{'no geometry' if bad.iloc[0] is None else bad.iloc[0].geom_type}")
        xy = np.column_stack([g.x.to_numpy(), g.y.to_numpy()])
    else:
        xc, yc = _find_column(points, x_field, "x"), _find_column(points, y_field, "y")
        if xc is not None and yc is not None:
            xy = np.column_stack([pd.to_numeric(points[xc], errors="coerce").to_numpy(float),
                                  pd.to_numeric(points[yc], errors="coerce").to_numpy(float)])
            if np.isnan(xy).any():
                raise FormatError(f"the {what} have empty or non-numeric coordinates in {xc!r}/{yc!r}")
            used |= {xc, yc}
    tc = _find_column(points, track_field, "track")
    fc = _find_column(points, floor_field, "floor")
    track = points[tc].to_numpy() if tc is not None else None
    floors = points[fc].to_numpy() if fc is not None else None
    used |= {c for c in (tc, fc, geom_col) if c is not None}
    attrs = pd.DataFrame(points[[c for c in points.columns if c not in used]]) if not long else pd.DataFrame()
    fp = Fingerprints(rssi=rssi, access_points=tuple(aps), ids=np.asarray(ids), xy=xy, crs=crs,
                      track=track, floor=floors, attributes=attrs, source=source)
    if floor is not None:
        if fp.floor is None:
            raise ArgumentError(f"floor={floor!r} selects a floor, but the {what} have no floor "
                                f"field {floor_field!r}")
        keep = np.array([str(v) == str(floor) for v in fp.floor])
        if not keep.any():
            raise ArgumentError(f"no fingerprint is on floor {floor!r}; the floors are "
                                f"{', '.join(sorted({str(v) for v in fp.floor}))}")
        fp = fp.subset(keep)
    return fp


def read_fingerprints(path, *, layer=None, **options):
    """Read fingerprints from a point layer (GeoPackage, Shapefile, ...) or a CSV table.

    Parameters
    ----------
    path : str or os.PathLike
        Vector file (layer ``fingerprints`` or the only layer, or ``layer``)
        or ``.csv``/``.txt`` table.
    layer : str, optional
    **options
        As for :func:`fingerprints_from_frame` (``format``, ``ap_prefix``,
        ``missing``, ``x_field``, ``floor`` ...).

    Returns
    -------
    Fingerprints
    """
    p = io.existing_path(path, "fingerprint file")
    if p.suffix.lower() in (".csv", ".txt", ".tsv"):
        frame = io.read_table(p, what="fingerprint table")
    else:
        name = io.choose_layer(p, io.list_layers(p, what="fingerprint layer"), layer,
                               preferred="fingerprints", what="fingerprint layer",
                               option="layer=... / --fp-layer") \
            if p.is_file() and p.suffix.lower() != ".shp" else None
        frame = _read_layer(p, name, what="fingerprint layer")
    return fingerprints_from_frame(frame, source=str(p), **options)


def _read_layer(path, layer=None, *, what):
    """:func:`indoortopo.io.read_vector`; a table without geometry is fine here (no warning)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        return io.read_vector(path, layer=layer, what=what)


# ---------------------------------------------------------------------------
# Rooms
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RoomsLayer:
    """A room layer as classes: polygons with ids, the door adjacency and provenance.

    Attributes
    ----------
    rooms : geopandas.GeoDataFrame
        ``room_id`` (int64) and polygon geometry, sorted by id.
    adjacency : ndarray of int64, shape (k, 2), or None
        Pairs of room ids joined through a door (``room_a < room_b``).
    source : str
        File the rooms were read from (or ``<in memory>``).
    checksum : str
        SHA-256 of the file, or of the ids and geometry for in-memory layers.
    """

    rooms: gpd.GeoDataFrame
    adjacency: "np.ndarray | None"
    source: str
    checksum: str

    @property
    def room_ids(self):
        return self.rooms["room_id"].to_numpy()

    @property
    def crs(self):
        return self.rooms.crs

    def __repr__(self):
        k = "no adjacency" if self.adjacency is None else f"{len(self.adjacency)} door links"
        return f"RoomsLayer({len(self.rooms)} rooms, {k}, source={self.source!r})"


def _pairs(adjacency, what):
    if adjacency is None:
        return None
    if isinstance(adjacency, pd.DataFrame):
        cols = [_find_column(adjacency, c, c) for c in ("room_a", "room_b")]
        if None in cols:
            raise FormatError(f"the {what} needs fields room_a and room_b")
        arr = adjacency[cols].to_numpy()
    else:
        arr = np.asarray(adjacency)
    arr = np.asarray(arr, dtype=np.int64).reshape(-1, 2)
    return np.unique(np.sort(arr, axis=1), axis=0)


def rooms_layer(rooms, adjacency=None, *, id_field="room_id", source="<in memory>", checksum=None):
    """A :class:`RoomsLayer` from a polygon GeoDataFrame and optional door adjacency.

    Parameters
    ----------
    rooms : geopandas.GeoDataFrame
        Polygons with an integer id field ``id_field``.
    adjacency : DataFrame with room_a, room_b, or array (k, 2), optional
        Rooms joined through a door (the ``adjacency`` layer of ``indoortopo rooms``).
    """
    if not isinstance(rooms, gpd.GeoDataFrame):
        raise ArgumentError(f"rooms must be a GeoDataFrame of polygons, got {type(rooms).__name__}")
    if len(rooms) == 0:
        raise FormatError(f"the room layer {source} is empty")
    idc = _find_column(rooms, id_field, "room id")
    if idc is None:
        raise FormatError(f"the room layer {source} has no field {id_field!r}; its fields are "
                          f"{', '.join(map(str, rooms.columns))} (give id_field=... / --room-id)")
    ids = pd.to_numeric(rooms[idc], errors="coerce")
    if ids.isna().any() or (ids != ids.round()).any():
        raise FormatError(f"field {idc!r} of the room layer {source} must hold integer room ids")
    ids = ids.to_numpy().astype(np.int64)
    if len(np.unique(ids)) != len(ids):
        raise FormatError(f"field {idc!r} of the room layer {source} has repeated ids; room ids "
                          "must be unique")
    if (ids <= 0).any():
        raise FormatError(f"room ids in {source} must be >= 1 (0 means 'no room' here)")
    kinds = set(rooms.geom_type.dropna())
    if not kinds or not kinds <= {"Polygon", "MultiPolygon"}:
        raise FormatError(f"the room layer {source} must hold polygons, got {', '.join(sorted(map(str, kinds))) or 'no geometry'}")
    gdf = gpd.GeoDataFrame({"room_id": ids}, geometry=list(rooms.geometry), crs=rooms.crs)
    gdf = gdf.sort_values("room_id").reset_index(drop=True)
    pairs = _pairs(adjacency, f"adjacency of {source}")
    if checksum is None:
        import hashlib
        h = hashlib.sha256()
        for i, g in zip(gdf["room_id"], gdf.geometry):
            h.update(int(i).to_bytes(8, "little", signed=True))
            h.update(g.wkb)
        checksum = h.hexdigest()
    return RoomsLayer(rooms=gdf, adjacency=pairs, source=source, checksum=checksum)


def read_rooms(path, *, layer=None, id_field="room_id"):
    """Read a room layer and its door adjacency.

    Parameters
    ----------
    path : str or os.PathLike
        GeoPackage of ``indoortopo rooms`` (layers ``rooms`` and
        ``adjacency``), or a room shapefile (``x_rooms.shp`` finds
        ``x_adjacency.shp`` beside it), or a folder of shapefiles.
    layer : str, optional
        Room layer name in a multi-layer file (default ``rooms``).
    id_field : str
        Room id field.

    Returns
    -------
    RoomsLayer
        Without an adjacency layer ``adjacency`` is None (the share of
        errors in door-adjacent rooms is then not reported).
    """
    p = io.existing_path(path, "room layer")
    adjacency = None
    if p.is_dir() or p.suffix.lower() == ".shp":
        rooms_path = p / "rooms.shp" if p.is_dir() else p
        if not rooms_path.is_file():
            raise FormatError(f"no rooms.shp in the folder {p}; give the room shapefile itself")
        stem = rooms_path.stem
        prefix = stem[: -len("rooms")] if stem.endswith("rooms") else None
        rooms = _read_layer(rooms_path, what="room layer")
        if prefix is not None and (rooms_path.parent / f"{prefix}adjacency.shp").is_file():
            adjacency = _read_layer(rooms_path.parent / f"{prefix}adjacency.shp", what="adjacency layer")
        checksum = io.dataset_checksum(rooms_path)
    else:
        names = io.list_layers(p, what="room layer")
        name = io.choose_layer(p, names, layer, preferred="rooms", what="room layer",
                               option="layer=... / --rooms-layer")
        rooms = _read_layer(p, name, what="room layer")
        if "adjacency" in names and name != "adjacency":
            adjacency = _read_layer(p, "adjacency", what="adjacency layer")
        checksum = io.dataset_checksum(p)
    return rooms_layer(rooms, adjacency, id_field=id_field, source=str(p), checksum=checksum)


def _as_rooms(rooms):
    if isinstance(rooms, RoomsLayer):
        return rooms
    if isinstance(rooms, gpd.GeoDataFrame):
        return rooms_layer(rooms)
    if isinstance(rooms, (str, os.PathLike)):
        return read_rooms(rooms)
    raise ArgumentError(f"rooms must be a RoomsLayer, a GeoDataFrame or a path, got {type(rooms).__name__}")


# ---------------------------------------------------------------------------
# Labelling
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LabelledFingerprints:
    """Fingerprints inside rooms with their room, and those outside every room.

    Attributes
    ----------
    fingerprints : Fingerprints
        The points inside a room.
    room : ndarray of int64, shape (n,)
        Room id of each of them.
    outside : Fingerprints
        The points outside every room (left out of training; listed in the report).
    rooms : RoomsLayer
    """

    fingerprints: Fingerprints
    room: np.ndarray
    outside: Fingerprints
    rooms: RoomsLayer

    def __len__(self):
        return len(self.fingerprints)


def _points_in_crs(xy, crs, rooms):
    """GeoDataFrame of points in the rooms' CRS (reprojected when both CRSs are known)."""
    pts = gpd.GeoDataFrame({"_i": np.arange(len(xy))}, geometry=[Point(p) for p in xy], crs=crs)
    if rooms.crs is None or crs is None:
        return pts.set_crs(rooms.crs, allow_override=True) if rooms.crs is not None else pts
    if pts.crs == rooms.crs:
        return pts
    try:
        return pts.to_crs(rooms.crs)
    except Exception as exc:
        raise FormatError(f"the fingerprints' CRS cannot be transformed to the rooms' CRS: {exc}; "
                          "give the fingerprints in the rooms' CRS") from None


def _room_at(points, rooms):
    """Room id at each point (0 outside); points on shared edges go to the lowest id.

    Point-in-polygon by bounding box then exact test (shapely 2 vectorised,
    shapely 1.8 prepared geometries), so no spatial index package is needed.
    """
    import shapely
    x, y = points.geometry.x.to_numpy(), points.geometry.y.to_numpy()
    out = np.zeros(len(points), dtype=np.int64)
    vectorised = hasattr(shapely, "intersects_xy")
    if not vectorised:
        from shapely.prepared import prep
    # rooms sorted by id: a point already labelled keeps the lowest id
    for rid, geom in zip(rooms.rooms["room_id"].to_numpy(), rooms.rooms.geometry):
        if geom is None or geom.is_empty:
            continue
        x0, y0, x1, y1 = geom.bounds
        cand = np.flatnonzero((out == 0) & (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1))
        if not len(cand):
            continue
        if vectorised:
            hit = shapely.intersects_xy(geom, x[cand], y[cand])
        else:
            pg = prep(geom)
            hit = np.array([pg.intersects(Point(x[i], y[i])) for i in cand], dtype=bool)
        out[cand[hit]] = int(rid)
    return out


def label_fingerprints(fingerprints, rooms):
    """Label fingerprints with the room they lie in (spatial join).

    Parameters
    ----------
    fingerprints : Fingerprints
        With positions, all on one floor.
    rooms : RoomsLayer, GeoDataFrame or path

    Returns
    -------
    LabelledFingerprints

    Warns
    -----
    OutsideRoomsWarning
        When some points lie outside every room (they are kept in ``outside``).

    Raises
    ------
    FormatError
        No positions, several floors, or no point inside any room (wrong CRS?).
    """
    rooms = _as_rooms(rooms)
    if not isinstance(fingerprints, Fingerprints):
        raise ArgumentError(f"fingerprints must be Fingerprints, got {type(fingerprints).__name__}")
    fp = fingerprints
    if fp.xy is None:
        raise FormatError(f"the fingerprints ({fp.source}) have no positions, so they cannot be "
                          "labelled with rooms: give point geometries or x/y fields (--x/--y)")
    if fp.floor is not None:
        floors = sorted({str(v) for v in fp.floor})
        if len(floors) > 1:
            raise ArgumentError(f"the fingerprints span the floors {', '.join(floors)}, but a room "
                                "layer is one floor: select one with floor=... (--floor)")
    room = _room_at(_points_in_crs(fp.xy, fp.crs, rooms), rooms)
    inside = room > 0
    if not inside.any():
        b = rooms.rooms.total_bounds
        raise FormatError(
            f"none of the {len(fp)} fingerprints lies in a room of {rooms.source} (rooms span "
            f"x {coord(b[0])}..{coord(b[2])}, y {coord(b[1])}..{coord(b[3])}; points x "
            f"{coord(fp.xy[:, 0].min())}..{coord(fp.xy[:, 0].max())}, y "
            f"{coord(fp.xy[:, 1].min())}..{coord(fp.xy[:, 1].max())}); "
            "check the CRS and the coordinate fields")
    out = fp.subset(~inside)
    if len(out):
        shown = ", ".join(map(str, out.ids[:10])) + (" ..." if len(out) > 10 else "")
        warnings.warn(f"{len(out)} of {len(fp)} fingerprints lie outside every room (ids {shown}); "
                      "they are left out of training", OutsideRoomsWarning, stacklevel=2)
    return LabelledFingerprints(fingerprints=fp.subset(inside), room=_readonly(room[inside]),
                                outside=out, rooms=rooms)


# ---------------------------------------------------------------------------
# Cross-validation groups and folds
# ---------------------------------------------------------------------------


def cv_groups(fingerprints, by="track", *, n_clusters=None, seed=0):
    """Cross-validation group of every fingerprint.

    Parameters
    ----------
    fingerprints : Fingerprints
    by : {"track", "cluster", "none"}
        ``track``: the survey track; ``cluster``: k-means clusters of the
        positions (``n_clusters``, default ``n // 10``: about ten neighbouring
        samples per cluster); ``none``: every sample its own group.
    seed : int
        For the k-means initialisation.

    Returns
    -------
    ndarray of int64, shape (n,)
    """
    choice(by, CV_GROUPS, "cv")
    n = len(fingerprints)
    if by == "none":
        return np.arange(n, dtype=np.int64)
    if by == "track":
        if fingerprints.track is None:
            raise ArgumentError("cv='track' needs a track field in the fingerprints (track_field=..., "
                                "--track-field); or use cv='cluster' to group by position")
        return pd.factorize(pd.Series(fingerprints.track).astype(str))[0].astype(np.int64)
    if fingerprints.xy is None:
        raise ArgumentError("cv='cluster' needs positions")
    k = int(n_clusters) if n_clusters is not None else max(2, n // 10)
    if not 2 <= k <= n:
        raise ArgumentError(f"n_clusters must be between 2 and the {n} samples, got {k}")
    from sklearn.cluster import KMeans
    km = KMeans(n_clusters=k, n_init=10, random_state=seed)
    return km.fit_predict(np.asarray(fingerprints.xy) - np.asarray(fingerprints.xy).mean(axis=0)).astype(np.int64)


def grouped_folds(groups, n_splits=5, *, seed=0):
    """Fold (0..n_splits-1) of every sample such that no group is in two folds.

    Uses :class:`sklearn.model_selection.GroupKFold` (folds of similar size);
    when every group is a single sample (``cv="none"``), a shuffled k-fold.

    Examples
    --------
    >>> groups = [7, 7, 3, 3, 3, 9, 1, 1]
    >>> folds = grouped_folds(groups, n_splits=2)
    >>> sorted(set(folds.tolist())), len(set(zip(groups, folds))) == len(set(groups))
    ([0, 1], True)
    """
    groups = np.asarray(groups)
    if isinstance(n_splits, bool) or not isinstance(n_splits, (int, np.integer)) or n_splits < 2:
        raise ArgumentError(f"n_splits must be an integer >= 2, got {n_splits!r}")
    n_groups = len(np.unique(groups))
    if n_groups < n_splits:
        raise ArgumentError(
            f"cross-validation with {n_splits} folds needs at least {n_splits} groups (tracks or "
            f"clusters), but there are {n_groups}; use fewer folds (--folds) or cv='cluster'")
    from sklearn.model_selection import GroupKFold, KFold
    if n_groups == len(groups):
        splitter = KFold(n_splits=n_splits, shuffle=True, random_state=seed).split(groups)
    else:
        splitter = GroupKFold(n_splits=n_splits).split(groups, groups=groups)
    fold = np.empty(len(groups), dtype=np.int64)
    for k, (_, test) in enumerate(splitter):
        fold[test] = k
    return fold


# ---------------------------------------------------------------------------
# Scores
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Scores:
    """Classification scores of predicted against true rooms.

    Attributes
    ----------
    accuracy : float
        Share of samples in the right room.
    balanced_accuracy : float
        Mean recall over the rooms that have samples.
    n, n_errors : int
    classes : ndarray of int64, shape (k,)
        Rooms in the confusion matrix (true or predicted), sorted.
    confusion : ndarray of int64, shape (k, k)
        ``confusion[i, j]``: samples of room ``classes[i]`` predicted as ``classes[j]``.
    per_room : pandas.DataFrame
        ``room_id, support, predicted, precision, recall, f1`` (NaN where undefined).
    door_adjacent : float or None
        Share of the errors whose predicted room is joined to the true room
        through a door; None without adjacency or without errors.
    """

    accuracy: float
    balanced_accuracy: float
    n: int
    n_errors: int
    classes: np.ndarray
    confusion: np.ndarray
    per_room: pd.DataFrame
    door_adjacent: "float | None"

    def as_dict(self):
        """The scalar scores as a plain dict."""
        return {"accuracy": self.accuracy, "balanced_accuracy": self.balanced_accuracy,
                "n": self.n, "n_errors": self.n_errors, "door_adjacent": self.door_adjacent}


def room_scores(true, pred, *, adjacency=None):
    """Scores of predicted rooms ``pred`` against true rooms ``true``.

    Parameters
    ----------
    true, pred : array_like of int, shape (n,)
    adjacency : array_like (k, 2), optional
        Room pairs joined through a door.

    Returns
    -------
    Scores

    Examples
    --------
    >>> s = room_scores([1, 1, 1, 2, 2, 3], [1, 1, 2, 2, 3, 1], adjacency=[(1, 2)])
    >>> round(s.accuracy, 3), round(s.balanced_accuracy, 3), s.n_errors, round(s.door_adjacent, 3)
    (0.5, 0.389, 3, 0.333)
    >>> s.confusion.tolist()
    [[2, 1, 0], [0, 1, 1], [1, 0, 0]]
    """
    true, pred = np.asarray(true).astype(np.int64), np.asarray(pred).astype(np.int64)
    if true.shape != pred.shape or true.ndim != 1 or len(true) == 0:
        raise ArgumentError(f"true and pred must be non-empty 1-D arrays of the same length, got "
                            f"shapes {true.shape} and {pred.shape}")
    classes = np.union1d(true, pred)
    ti, pi = np.searchsorted(classes, true), np.searchsorted(classes, pred)
    k = len(classes)
    conf = np.bincount(ti * k + pi, minlength=k * k).reshape(k, k)
    tp = np.diag(conf).astype(float)
    support, predicted = conf.sum(axis=1), conf.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        recall = np.where(support > 0, tp / np.maximum(support, 1), np.nan)
        precision = np.where(predicted > 0, tp / np.maximum(predicted, 1), np.nan)
        f1 = np.where((precision + recall) > 0, 2 * precision * recall / (precision + recall), 0.0)
        f1 = np.where(np.isnan(precision) | np.isnan(recall), np.nan, f1)
    wrong = true != pred
    door = None
    if adjacency is not None and wrong.any():
        pairs = _pairs(adjacency, "adjacency")
        links = {(int(a), int(b)) for a, b in pairs}
        lo, hi = np.minimum(true[wrong], pred[wrong]), np.maximum(true[wrong], pred[wrong])
        door = float(np.mean([(int(a), int(b)) in links for a, b in zip(lo, hi)]))
    per_room = pd.DataFrame({"room_id": classes, "support": support, "predicted": predicted,
                             "precision": precision, "recall": recall, "f1": f1})
    return Scores(accuracy=float(np.mean(~wrong)), balanced_accuracy=float(np.nanmean(recall[support > 0])),
                  n=int(len(true)), n_errors=int(wrong.sum()), classes=_readonly(classes),
                  confusion=_readonly(conf), per_room=per_room, door_adjacent=door)


@dataclass(frozen=True, eq=False)
class Baseline:
    """Scores of a baseline under the same cross-validation folds.

    Attributes
    ----------
    name, description : str
    accuracy : float
        Accuracy on the baseline's own classes (grid cells, or rooms).
    balanced_accuracy : float
    n_classes : int
    room_accuracy : float
        Accuracy in rooms (grid: the predicted cell's most common training room).
    position_error : float or None
        Median distance (map units) of the position estimate (nearest fingerprints).
    parameters : dict
    """

    name: str
    description: str
    accuracy: float
    balanced_accuracy: float
    n_classes: int
    room_accuracy: float
    position_error: "float | None"
    parameters: dict

    def as_dict(self):
        return {"name": self.name, "description": self.description, "accuracy": self.accuracy,
                "balanced_accuracy": self.balanced_accuracy, "n_classes": self.n_classes,
                "room_accuracy": self.room_accuracy, "position_error": self.position_error,
                **self.parameters}


# ---------------------------------------------------------------------------
# Models
# ---------------------------------------------------------------------------


def _versions():
    import joblib
    import scipy
    import sklearn
    return {"indoortopo": _indoortopo_version, "scikit-learn": sklearn.__version__,
            "numpy": np.__version__, "scipy": scipy.__version__, "joblib": joblib.__version__,
            "geopandas": gpd.__version__, "python": platform.python_version()}


@dataclass(frozen=True, eq=False)
class RoomModel:
    """A trained room classifier with everything needed to apply it safely.

    Attributes
    ----------
    pipeline : sklearn.pipeline.Pipeline
        :class:`RSSIFeatures` then the classifier.
    access_points : tuple of str
        The access points, in feature order; fingerprints must have exactly these.
    classes : ndarray of int64
        Room ids the classifier knows (rooms with training samples).
    classifier : str
    scaling : str
    not_heard : float
        dBm value given to access points not heard.
    rooms : dict
        ``source`` (path), ``checksum`` (SHA-256), ``room_ids``, ``crs`` (WKT),
        ``wkb`` (room polygons), ``adjacency`` (pairs or None).
    versions : dict
        Library versions at training time.
    scores : dict
        Cross-validated scores at training time.
    parameters : dict
    created : str
        ISO time of training (UTC).
    """

    pipeline: object
    access_points: tuple
    classes: np.ndarray
    classifier: str
    scaling: str
    not_heard: float
    rooms: dict
    versions: dict
    scores: dict
    parameters: dict
    created: str

    def __repr__(self):
        return (f"RoomModel({self.classifier}, {len(self.classes)} rooms, {len(self.access_points)} "
                f"access points, trained on {self.rooms.get('source')!r})")

    @cached_property
    def rooms_frame(self):
        """The room polygons the model was trained on (GeoDataFrame with room_id)."""
        from shapely import wkb
        return gpd.GeoDataFrame({"room_id": np.asarray(self.rooms["room_ids"], dtype=np.int64)},
                                geometry=[wkb.loads(b) for b in self.rooms["wkb"]], crs=self.rooms["crs"])

    def check_access_points(self, fingerprints):
        """Column order that aligns ``fingerprints`` with the model, or AccessPointMismatchError."""
        have, need = list(fingerprints.access_points), list(self.access_points)
        if set(have) != set(need):
            missing = [a for a in need if a not in set(have)]
            extra = [a for a in have if a not in set(need)]

            def few(v):
                return ", ".join(v[:8]) + (" ..." if len(v) > 8 else "")
            parts = []
            if missing:
                parts.append(f"{len(missing)} of the model's access points are missing ({few(missing)})")
            if extra:
                parts.append(f"{len(extra)} are unknown to the model ({few(extra)})")
            raise AccessPointMismatchError(
                f"the fingerprints ({fingerprints.source}) do not have the access points the model "
                f"was trained on: {'; '.join(parts)}.  The model needs exactly its "
                f"{len(need)} access points ({few(need)}), as fields with these names; rename the "
                "fields, or train a new model on fingerprints with these access points")
        pos = {a: j for j, a in enumerate(have)}
        return np.array([pos[a] for a in need], dtype=np.int64)

    def predict(self, fingerprints):
        """Predict the room of each fingerprint; see :func:`predict_rooms`."""
        return predict_rooms(self, fingerprints)

    def save(self, path):
        """Write the model as a joblib file (``.joblib``), atomically; returns the path."""
        payload = {"format": MODEL_FORMAT, **{f: getattr(self, f) for f in (
            "pipeline", "access_points", "classifier", "scaling", "not_heard", "rooms", "versions",
            "scores", "parameters", "created")}, "classes": np.asarray(self.classes)}
        return io.write_joblib(path, payload, kind="model", compress=3)


def load_model(path):
    """Read a model saved by :meth:`RoomModel.save`.

    Raises
    ------
    InputFileError
        No such file.
    FormatError
        Not an indoortopo room model.
    """
    payload = io.read_joblib(path, what="model file")
    p = io.existing_path(path, "model file")
    if not isinstance(payload, Mapping) or payload.get("format") != MODEL_FORMAT:
        raise FormatError(f"{p} is not an indoortopo room model (made by 'indoortopo positioning "
                          "train' or RoomModel.save)")
    data = dict(payload)
    data.pop("format")
    return RoomModel(**data)


# ---------------------------------------------------------------------------
# Training
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class TrainingResult:
    """Result of :func:`train_room_classifier`.

    Attributes
    ----------
    model : RoomModel
        Trained on all labelled fingerprints.
    scores : Scores
        Cross-validated (out-of-fold) room scores.
    baselines : dict of str -> Baseline
        ``grid`` and ``nearest`` (empty when not asked for).
    labelled : LabelledFingerprints
    groups, folds : ndarray of int64, shape (n,)
        CV group and test fold of every labelled fingerprint.
    cv_room, cv_probability : ndarray, shape (n,)
        Out-of-fold predicted room and its probability.
    parameters : dict
    """

    model: RoomModel
    scores: Scores
    baselines: dict
    labelled: LabelledFingerprints
    groups: np.ndarray
    folds: np.ndarray
    cv_room: np.ndarray
    cv_probability: np.ndarray
    parameters: dict

    @cached_property
    def validation_layer(self):
        """Labelled fingerprints as points with ``fold``, ``room_id``, ``cv_room``, ``cv_prob``, ``correct``, ``door_err``."""
        lab = self.labelled
        fp = lab.fingerprints
        adj = lab.rooms.adjacency
        links = set() if adj is None else {(int(a), int(b)) for a, b in adj}
        wrong = self.cv_room != lab.room
        door = [int(w and (min(a, b), max(a, b)) in links) for w, a, b in zip(wrong, lab.room, self.cv_room)]
        cols = {"fp_id": fp.ids}
        if fp.track is not None:
            cols["track"] = fp.track
        cols.update({"cv_group": self.groups, "fold": self.folds, "room_id": lab.room,
                     "cv_room": self.cv_room, "cv_prob": self.cv_probability,
                     "correct": (~wrong).astype(np.int64), "door_err": np.asarray(door, dtype=np.int64)})
        return gpd.GeoDataFrame(cols, geometry=[Point(p) for p in fp.xy], crs=lab.rooms.crs)

    @cached_property
    def outside_layer(self):
        """Fingerprints outside every room, as points with ``fp_id``."""
        out = self.labelled.outside
        xy = out.xy if out.xy is not None else np.empty((0, 2))
        return gpd.GeoDataFrame({"fp_id": out.ids}, geometry=[Point(p) for p in xy],
                                crs=self.labelled.rooms.crs)

    def summary(self):
        """A few lines for humans: scores, baselines, outside points."""
        s = self.scores
        lines = [f"{self.model.classifier} on {len(self.labelled)} fingerprints, {len(self.model.classes)} "
                 f"rooms, {len(self.model.access_points)} access points; {self.parameters['n_splits']}-fold "
                 f"cross-validation grouped by {self.parameters['cv']}",
                 f"room accuracy {s.accuracy:.3f}, balanced accuracy {s.balanced_accuracy:.3f}, "
                 f"{s.n_errors} errors"
                 + (f", {100 * s.door_adjacent:.0f}% of them in a room next door"
                    if s.door_adjacent is not None else "")]
        for b in self.baselines.values():
            lines.append(f"baseline {b.name}: accuracy {b.accuracy:.3f} over {b.n_classes} classes, "
                         f"room accuracy {b.room_accuracy:.3f}"
                         + (f", median position error {b.position_error:.2f}" if b.position_error is not None else ""))
        if len(self.labelled.outside):
            lines.append(f"{len(self.labelled.outside)} fingerprints outside every room were left out")
        return "\n".join(lines)


def _check_seed(seed):
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ArgumentError(f"seed must be an integer >= 0, got {seed!r}")
    return int(seed)


def _oof(make, X, y, folds, n_splits):
    """Out-of-fold predicted class and its probability."""
    pred = np.empty(len(y), dtype=y.dtype)
    prob = np.zeros(len(y))
    for k in range(n_splits):
        test = folds == k
        train = ~test
        model = make(int(train.sum()))
        model.fit(X[train], y[train])
        p = model.predict_proba(X[test])
        cls = model.classes_
        best = np.argmax(p, axis=1)
        pred[test] = cls[best]
        prob[test] = p[np.arange(len(best)), best]
    return pred, prob


def _grid_baseline(make, X, y, xy, folds, n_splits, rooms_layer_, cell):
    ij = np.floor((xy - xy.min(axis=0)) / cell).astype(np.int64)
    cells = ij[:, 0] * (ij[:, 1].max() + 1) + ij[:, 1]
    pred_cell, _ = _oof(make, X, cells, folds, n_splits)
    room_pred = np.zeros(len(y), dtype=np.int64)
    for k in range(n_splits):
        test, train = folds == k, folds != k
        majority = pd.DataFrame({"c": cells[train], "r": y[train]}).groupby("c")["r"].agg(
            lambda s: s.value_counts().sort_index().idxmax())
        room_pred[test] = majority.reindex(pred_cell[test]).fillna(0).to_numpy().astype(np.int64)
    s = room_scores(cells, pred_cell)
    return Baseline(
        name="grid", description=f"same classifier, square grid cells of {cell:.3g} map units "
        "(the rooms' mean area) as classes", accuracy=s.accuracy, balanced_accuracy=s.balanced_accuracy,
        n_classes=int(len(np.unique(cells))), room_accuracy=float(np.mean(room_pred == y)),
        position_error=None, parameters={"cell": float(cell)})


def _nearest_baseline(X, y, xy, folds, n_splits, rooms, floor, scaling, k, crs):
    from sklearn.neighbors import NearestNeighbors
    feats = RSSIFeatures(floor=floor, scaling=scaling).fit(X).transform(X)
    est = np.empty_like(xy)
    for f in range(n_splits):
        test, train = folds == f, folds != f
        kk = min(k, int(train.sum()))
        nn = NearestNeighbors(n_neighbors=kk).fit(feats[train])
        idx = nn.kneighbors(feats[test], return_distance=False)
        est[test] = xy[train][idx].mean(axis=1)
    pts = _points_in_crs(est, crs, rooms)
    room = _room_at(pts, rooms)
    for i in np.flatnonzero(room == 0):  # estimate in a wall: the nearest room
        d = rooms.rooms.distance(pts.geometry.iloc[i])
        room[i] = int(rooms.rooms["room_id"].iloc[int(np.argmin(d.to_numpy()))])
    s = room_scores(y, room)
    err = np.hypot(*(est - xy).T)
    return Baseline(
        name="nearest", description=f"position = mean of the {k} nearest survey fingerprints in signal "
        "space, mapped to the room it falls in", accuracy=s.accuracy,
        balanced_accuracy=s.balanced_accuracy, n_classes=int(len(np.unique(y))), room_accuracy=s.accuracy,
        position_error=float(np.median(err)), parameters={"k": int(k), "mean_error": float(err.mean())})


def train_room_classifier(fingerprints, rooms=None, *, classifier="knn", options=None, scaling="positive",
                          not_heard=-110.0, cv="track", n_splits=5, n_clusters=None, baselines=True,
                          grid_cell=None, nearest_k=3, seed=0, progress=None):
    """Train a room classifier and validate it with grouped cross-validation.

    Parameters
    ----------
    fingerprints : Fingerprints or LabelledFingerprints
        Survey fingerprints with positions (labelled here with ``rooms``).
    rooms : RoomsLayer, GeoDataFrame or path
        The room layer (needed unless ``fingerprints`` is labelled already).
    classifier : str or scikit-learn classifier
        A name of :data:`CLASSIFIERS` (default ``"knn"``) or an estimator
        with ``predict_proba`` (cloned).
    options : dict, optional
        Keyword arguments for the named classifier (e.g. ``{"n_neighbors": 3}``).
    scaling : {"positive", "powed", "exponential", "none"}
        RSSI representation (default ``positive``: dBm above ``not_heard``) (see :class:`RSSIFeatures`).
    not_heard : float
        dBm value of access points not heard (and the floor of all RSSI).
    cv : {"track", "cluster", "none"}
        Grouping of the cross-validation (see :func:`cv_groups`).
    n_splits : int
        Folds (>= 2).
    baselines : bool
        Also score the grid-cell and nearest-fingerprint baselines.
    grid_cell : float, optional
        Grid cell side of the grid baseline (default: the square root of the
        rooms' mean area).
    nearest_k : int
        Neighbours averaged by the nearest-fingerprint baseline.
    seed : int
    progress : callable, optional
        ``progress(fraction, message)``; return False to cancel.

    Returns
    -------
    TrainingResult
    """
    prog = Progress(progress)
    seed = _check_seed(seed)
    name = check_classifier(classifier)
    choice(scaling, SCALINGS, "scaling")
    choice(cv, CV_GROUPS, "cv")
    if not isinstance(not_heard, (int, float, np.integer, np.floating)) or isinstance(not_heard, bool) \
            or not -200 <= not_heard < 0:
        raise ArgumentError(f"not_heard must be a dBm value between -200 and 0, got {not_heard!r}")
    if isinstance(nearest_k, bool) or not isinstance(nearest_k, (int, np.integer)) or nearest_k < 1:
        raise ArgumentError(f"nearest_k must be an integer >= 1, got {nearest_k!r}")
    if grid_cell is not None and not (isinstance(grid_cell, (int, float)) and grid_cell > 0):
        raise ArgumentError(f"grid_cell must be a positive length, got {grid_cell!r}")
    prog(0.0, "labelling fingerprints with rooms")
    if isinstance(fingerprints, LabelledFingerprints):
        lab = fingerprints
    else:
        if rooms is None:
            raise ArgumentError("rooms is needed to label the fingerprints")
        lab = label_fingerprints(fingerprints, rooms)
    fp, y, rl = lab.fingerprints, np.asarray(lab.room, dtype=np.int64), lab.rooms
    if len(np.unique(y)) < 2:
        raise FormatError(f"all {len(y)} labelled fingerprints are in room {y[0]}; a room classifier "
                          "needs samples in at least two rooms")
    X = np.asarray(fp.rssi)
    groups = cv_groups(fp, cv, n_clusters=n_clusters, seed=seed)
    folds = grouped_folds(groups, n_splits, seed=seed)

    def make(n_train):
        return make_pipeline(classifier, floor=float(not_heard), scaling=scaling, seed=seed,
                             n_train=n_train, options=options)

    prog(0.1, f"cross-validating {name} ({n_splits} folds grouped by {cv})")
    cv_room, cv_prob = _oof(make, X, y, folds, n_splits)
    scores = room_scores(y, cv_room, adjacency=rl.adjacency)
    base = {}
    if baselines:
        prog(0.45, "baseline: grid cells as classes")
        present = rl.rooms[rl.rooms["room_id"].isin(np.unique(y))]
        cell = float(grid_cell) if grid_cell is not None else math.sqrt(float(present.area.mean()))
        base["grid"] = _grid_baseline(make, X, y, np.asarray(fp.xy), folds, n_splits, rl, cell)
        prog(0.7, "baseline: nearest fingerprints' position")
        base["nearest"] = _nearest_baseline(X, y, np.asarray(fp.xy), folds, n_splits, rl,
                                            float(not_heard), scaling, int(nearest_k), fp.crs)
    prog(0.85, "training on all fingerprints")
    final = make(len(y)).fit(X, y)
    reps = rl.rooms.geometry.representative_point()
    crs = rl.rooms.crs.to_wkt() if rl.rooms.crs is not None else None
    params = {"classifier": name, "options": dict(options or {}), "scaling": scaling,
              "not_heard": float(not_heard), "cv": cv, "n_splits": int(n_splits),
              "n_clusters": n_clusters, "seed": seed, "n_samples": int(len(y)),
              "n_outside": int(len(lab.outside)), "fingerprints": fp.source}
    model = RoomModel(
        pipeline=final, access_points=fp.access_points, classes=_readonly(final.classes_.astype(np.int64)),
        classifier=name, scaling=scaling, not_heard=float(not_heard),
        rooms={"source": rl.source, "checksum": rl.checksum,
               "room_ids": [int(i) for i in rl.room_ids], "crs": crs,
               "wkb": [g.wkb for g in rl.rooms.geometry],
               "rep_xy": [(float(p.x), float(p.y)) for p in reps],
               "adjacency": None if rl.adjacency is None else rl.adjacency.tolist()},
        versions=_versions(),
        scores={**scores.as_dict(), "baselines": {k: b.as_dict() for k, b in base.items()}},
        parameters=params,
        created=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"))
    prog(1.0, f"room accuracy {scores.accuracy:.3f} (grouped by {cv})")
    return TrainingResult(model=model, scores=scores, baselines=base, labelled=lab,
                          groups=_readonly(groups), folds=_readonly(folds), cv_room=_readonly(cv_room),
                          cv_probability=_readonly(cv_prob), parameters=params)


# ---------------------------------------------------------------------------
# Prediction
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Prediction:
    """Predicted rooms of fingerprints.

    Attributes
    ----------
    room : ndarray of int64, shape (n,)
        Most probable room.
    probability : ndarray of float64, shape (n,)
    runner_up : ndarray of int64, shape (n,)
        Second most probable room (0 if the model knows one room only).
    runner_up_probability : ndarray of float64, shape (n,)
    fingerprints : Fingerprints
    model : RoomModel
    """

    room: np.ndarray
    probability: np.ndarray
    runner_up: np.ndarray
    runner_up_probability: np.ndarray
    fingerprints: Fingerprints
    model: RoomModel

    def __len__(self):
        return len(self.room)

    @cached_property
    def layer(self):
        """Points with ``fp_id, room_id, prob, runner_up, runner_pr, located``.

        Fingerprints with a position keep it (``located = "survey"``); others
        are placed at a representative point of their predicted room
        (``located = "room"``).
        """
        fp, m = self.fingerprints, self.model
        rep = dict(zip(m.rooms["room_ids"], m.rooms["rep_xy"]))
        if fp.xy is not None:
            pts = _points_in_crs(fp.xy, fp.crs, RoomsLayer(m.rooms_frame, None, "", ""))
            geoms, located = list(pts.geometry), ["survey"] * len(fp)
        else:
            geoms, located = [Point(rep[int(r)]) for r in self.room], ["room"] * len(fp)
        cols = {"fp_id": fp.ids}
        if fp.track is not None:
            cols["track"] = fp.track
        cols.update({"room_id": self.room, "prob": self.probability, "runner_up": self.runner_up,
                     "runner_pr": self.runner_up_probability, "located": located})
        return gpd.GeoDataFrame(cols, geometry=geoms, crs=m.rooms["crs"])

    @cached_property
    def counts(self):
        """Table ``room_id, count, share, mean_prob`` over every room of the model's room layer."""
        ids = np.asarray(self.model.rooms["room_ids"], dtype=np.int64)
        df = pd.DataFrame({"room_id": self.room, "prob": self.probability})
        g = df.groupby("room_id")["prob"]
        count = g.size().reindex(ids, fill_value=0).to_numpy().astype(np.int64)
        mean = g.mean().reindex(ids).to_numpy()
        return pd.DataFrame({"room_id": ids, "count": count, "share": count / max(len(self.room), 1),
                             "mean_prob": mean})

    @cached_property
    def counts_layer(self):
        """The model's room polygons with ``count, share, mean_prob`` (for the hot-spot tool)."""
        rooms = self.model.rooms_frame
        return gpd.GeoDataFrame(self.counts.merge(rooms, on="room_id"), geometry="geometry",
                                crs=rooms.crs)


def predict_rooms(model, fingerprints):
    """Predict the room, its probability and the runner-up for each fingerprint.

    Parameters
    ----------
    model : RoomModel
    fingerprints : Fingerprints
        With exactly the model's access points (any field order).

    Returns
    -------
    Prediction

    Raises
    ------
    AccessPointMismatchError
        When the access points differ from the model's.
    """
    if not isinstance(model, RoomModel):
        raise ArgumentError(f"model must be a RoomModel (load_model(path)), got {type(model).__name__}")
    if not isinstance(fingerprints, Fingerprints):
        raise ArgumentError(f"fingerprints must be Fingerprints, got {type(fingerprints).__name__}")
    order = model.check_access_points(fingerprints)
    X = np.asarray(fingerprints.rssi)[:, order]
    p = model.pipeline.predict_proba(X)
    cls = np.asarray(model.pipeline.classes_, dtype=np.int64)
    rank = np.argsort(-p, axis=1, kind="stable")
    rows = np.arange(len(X))
    best = rank[:, 0]
    if p.shape[1] > 1:
        second = rank[:, 1]
        runner, runner_p = cls[second], p[rows, second]
    else:
        runner, runner_p = np.zeros(len(X), dtype=np.int64), np.zeros(len(X))
    return Prediction(room=_readonly(cls[best]), probability=_readonly(p[rows, best]),
                      runner_up=_readonly(runner), runner_up_probability=_readonly(runner_p),
                      fingerprints=fingerprints, model=model)
