"""Wi-Fi fingerprints: survey measurements of access point signal strengths, read from a
point layer or table in wide or long format.

Part of :mod:`indoortopo.positioning`, which re-exports the public names.
"""

import re
import warnings
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd
import geopandas as gpd
from shapely.geometry import Point

from .. import io
from .._validate import choice
from ..errors import ArgumentError, FormatError

__all__ = ["AccessPointMismatchError", "OutsideRoomsWarning", "Fingerprints", "read_fingerprints", "fingerprints_from_frame"]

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
