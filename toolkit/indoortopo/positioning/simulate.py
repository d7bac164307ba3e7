"""Simulated Wi-Fi fingerprint surveys on a floorplan raster.

Received signal strength of access point *a* at point *p* (dBm)::

    RSSI = P1 - 10 n log10(max(d, d0) / 1 m) - W * walls(a, p) + X,   X ~ N(0, sigma^2)

with ``P1`` the RSSI at 1 m (``tx_power``), ``n`` the path-loss exponent,
``d`` the distance in map units (metres on a metric plan), ``W`` the
attenuation per wall (``wall_db``) and ``walls`` the number of *blocked
runs* on the line of sight between the two pixels (each stretch of blocked
pixels the straight line enters counts once: walls, but also pillars and
furniture drawn on the plan).  ``X`` is log-normal shadowing (normal in
dB), drawn independently per measurement.  Readings below ``threshold`` are
not heard.

Survey points lie along *tracks*: a random walk on the room graph (a room
never directly repeated when another door exists), with a correlated random
walk of ``points_per_room`` measurement points ``step`` apart inside each
visited room, entering it at its door.

Everything is deterministic for a given ``seed``.

Examples
--------
>>> from indoortopo import synthetic
>>> from indoortopo.io import floorplan_from_array
>>> plan = synthetic.two_rooms_and_door()
>>> s = simulate_survey(floorplan_from_array(plan.free, pixel_size=0.1), n_tracks=4, seed=1)
>>> len(s.fingerprints), s.fingerprints.access_points   # 4 tracks x 5 rooms x 6 points
(120, ('ap_001',))
>>> int(s.walls.max())   # both rooms see the access point through the door or across one wall
1
"""

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd
import geopandas as gpd
from shapely.geometry import Point

from .._validate import Progress, coord
from ..errors import ArgumentError
from ..io import Floorplan
from ..topology.vector import local_crs, pixel_to_map
from .fingerprints import Fingerprints

__all__ = ["SimulatedSurvey", "simulate_survey", "count_walls", "place_access_points"]

_CHUNK = 1 << 22  # line samples per block in count_walls


def count_walls(free, src, dst):
    """Blocked runs crossed by straight lines between pixel positions.

    Parameters
    ----------
    free : ndarray of bool, shape (rows, cols)
        True = free.  Pixels outside the raster count as blocked.
    src : array_like, shape (2,) or (n, 2)
        Line starts, continuous (row, col) pixel coordinates.
    dst : array_like, shape (n, 2)
        Line ends.

    Returns
    -------
    ndarray of int64, shape (n,)
        Number of times each line enters a blocked pixel from a free one (a
        DDA line sampled at most one pixel apart along its major axis, so it
        visits every row and column it crosses and cannot skip an axis-aligned wall).

    Examples
    --------
    >>> free = np.ones((5, 9), bool); free[:, 3] = False; free[:, 5:7] = False
    >>> count_walls(free, (2.5, 0.5), [[2.5, 8.5], [2.5, 2.5], [0.5, 4.5]]).tolist()
    [2, 0, 1]
    """
    free = np.asarray(free, dtype=bool)
    dst = np.atleast_2d(np.asarray(dst, dtype=float))
    src = np.broadcast_to(np.asarray(src, dtype=float), dst.shape)
    rows, cols = free.shape
    delta = dst - src
    n_steps = np.ceil(np.abs(delta).max(axis=1)).astype(np.int64) + 1
    out = np.zeros(len(dst), dtype=np.int64)
    order = np.argsort(n_steps, kind="stable")
    i = 0
    while i < len(order):
        # lines of similar length together, at most _CHUNK samples per block
        j = i + 1
        while j < len(order) and (j - i + 1) * n_steps[order[j]] <= _CHUNK:
            j += 1
        idx = order[i:j]
        steps = int(n_steps[idx].max())
        t = np.minimum(np.arange(steps + 1)[None, :] / n_steps[idx, None], 1.0)
        r = np.floor(src[idx, 0, None] + t * delta[idx, 0, None]).astype(np.int64)
        c = np.floor(src[idx, 1, None] + t * delta[idx, 1, None]).astype(np.int64)
        inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
        blocked = ~inside
        blocked[inside] = ~free[r[inside], c[inside]]
        out[idx] = np.count_nonzero(blocked[:, 1:] & ~blocked[:, :-1], axis=1)
        i = j
    return out


@dataclass(frozen=True, eq=False)
class SimulatedSurvey:
    """Result of :func:`simulate_survey`.

    Attributes
    ----------
    fingerprints : Fingerprints
        Positions in the plan's CRS, ``track`` per point, and in
        ``attributes`` the fields ``seq`` (order along the track) and
        ``sim_room`` (room of the point in the simulator's segmentation).
    access_points : geopandas.GeoDataFrame
        ``ap_id``, ``room_id`` and point geometry.
    walls : ndarray of int64, shape (n, m)
        Walls between each point and each access point.
    rooms : indoortopo.topology.rooms.Rooms
        The segmentation the survey walked through (same ids as
        ``indoortopo rooms`` gives for the plan).
    plan : Floorplan
    parameters : dict
    """

    fingerprints: Fingerprints
    access_points: gpd.GeoDataFrame
    walls: np.ndarray
    rooms: object
    plan: Floorplan
    parameters: dict

    @cached_property
    def layers(self):
        """``{"fingerprints": points, "access_points": points}`` (not heard = ``missing``)."""
        return {"fingerprints": self.fingerprints.frame(missing=self.parameters["missing"]),
                "access_points": self.access_points}


def place_access_points(rooms, *, n=None, rooms_per_ap=2, seed=0):
    """Rooms to put one access point in each: spread out by farthest-point sampling.

    Parameters
    ----------
    rooms : indoortopo.topology.rooms.Rooms
    n : int, optional
        Number of access points (default ``ceil(rooms / rooms_per_ap)``).
    rooms_per_ap : int
    seed : int
        Picks the first room.

    Returns
    -------
    ndarray of int64
        Room ids (1-based), one per access point, in placement order.
    """
    count = rooms.count
    if n is None:
        if isinstance(rooms_per_ap, bool) or not isinstance(rooms_per_ap, (int, np.integer)) or rooms_per_ap < 1:
            raise ArgumentError(f"rooms_per_ap must be an integer >= 1, got {rooms_per_ap!r}")
        n = math.ceil(count / rooms_per_ap)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= count:
        raise ArgumentError(f"the number of access points must be an integer from 1 to the "
                            f"{count} rooms, got {n!r}; give access point positions for more")
    rep = rooms.rep.astype(float)
    rng = np.random.default_rng(seed)
    chosen = [int(rng.integers(count))]
    d = np.hypot(*(rep - rep[chosen[0]]).T)
    while len(chosen) < n:
        k = int(np.argmax(d))
        chosen.append(k)
        d = np.minimum(d, np.hypot(*(rep - rep[k]).T))
    return np.asarray(chosen, dtype=np.int64) + 1


def _map_to_pixel(transform, xy):
    a, b, c, d, e, f = tuple(transform)[:6]
    det = a * e - b * d
    x, y = xy[:, 0] - c, xy[:, 1] - f
    col = (e * x - b * y) / det
    row = (-d * x + a * y) / det
    return np.column_stack([row, col])


def _walk_in_room(labels, room, start, n_points, step_px, rng):
    """Correlated random walk of n_points inside ``room`` from ``start`` (row, col)."""
    rows, cols = labels.shape

    def ok(p, q):
        k = max(2, int(math.ceil(step_px)) + 1)
        t = np.linspace(0.0, 1.0, k)
        pts = p[None, :] + t[:, None] * (q - p)[None, :]
        r, c = np.floor(pts[:, 0]).astype(int), np.floor(pts[:, 1]).astype(int)
        if (r < 0).any() or (r >= rows).any() or (c < 0).any() or (c >= cols).any():
            return False
        return bool((labels[r, c] == room).all())

    pos = np.asarray(start, dtype=float)
    heading = rng.uniform(0, 2 * math.pi)
    out = [pos.copy()]
    while len(out) < n_points:
        moved = False
        for attempt in range(24):
            h = heading + rng.normal(0, 0.4) if attempt == 0 else rng.uniform(0, 2 * math.pi)
            q = pos + step_px * np.array([math.sin(h), math.cos(h)])
            if ok(pos, q):
                pos, heading, moved = q, h, True
                break
        if not moved:  # a cramped spot: shorter steps, then stay
            for _ in range(24):
                h = rng.uniform(0, 2 * math.pi)
                q = pos + 0.3 * step_px * np.array([math.sin(h), math.cos(h)])
                if ok(pos, q):
                    pos = q
                    break
        out.append(pos.copy())
    return out


def _entry(labels, rooms, room, door, rng):
    """A point of ``room`` just inside ``door`` (or a random pixel of the room)."""
    if door is None:
        rr, cc = np.nonzero(labels == room)
        k = int(rng.integers(len(rr)))
        return np.array([rr[k] + rng.uniform(0.2, 0.8), cc[k] + rng.uniform(0.2, 0.8)])
    d = rooms.doors
    px = d.pixels[d.pixel_door == door]
    px = px[labels[px[:, 0], px[:, 1]] == room]
    if len(px) == 0:
        return _entry(labels, rooms, room, None, rng)
    k = int(np.argmin(np.hypot(*(px + 0.5 - d.center[door]).T)))
    return px[k] + 0.5


def _tracks(rooms, n_tracks, rooms_per_track, points_per_room, step_px, rng):
    labels = rooms.labels
    d = rooms.doors
    links = [[] for _ in range(rooms.count + 1)]
    for k, (a, b) in enumerate(zip(d.room_a, d.room_b)):
        links[int(a)].append((int(b), k))
        links[int(b)].append((int(a), k))
    out = []
    for t in range(n_tracks):
        room = int(rng.integers(1, rooms.count + 1))
        prev, door = None, None
        seq = 0
        for _ in range(rooms_per_track):
            start = _entry(labels, rooms, room, door, rng)
            for p in _walk_in_room(labels, room, start, points_per_room, step_px, rng):
                out.append((t, seq, room, p[0], p[1]))
                seq += 1
            options = [(b, k) for b, k in links[room] if b != prev] or links[room]
            if not options:
                break
            prev = room
            room, door = options[int(rng.integers(len(options)))]
    return np.array(out, dtype=float)


def _check_number(name, value, *, low=None, high=None):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value):
        raise ArgumentError(f"{name} must be a finite number, got {value!r}")
    if (low is not None and value < low) or (high is not None and value > high):
        rng = f">= {low}" if high is None else (f"<= {high}" if low is None else f"between {low} and {high}")
        raise ArgumentError(f"{name} must be {rng}, got {value!r}")
    return float(value)


def _check_count(name, value, low=1):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ArgumentError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def simulate_survey(plan, *, rooms=None, access_points=None, n_access_points=None, rooms_per_ap=2,
                    tx_power=-35.0, path_loss_exponent=2.2, wall_db=10.0, shadowing_db=4.0,
                    threshold=-100.0, n_tracks=None, rooms_per_track=5, points_per_room=6, step=1.0,
                    missing=100, seed=0, progress=None):
    """Simulate a Wi-Fi fingerprint survey on a floorplan.

    Parameters
    ----------
    plan : Floorplan
        Walkable raster; distances are in its map units (use a metric plan).
    rooms : Rooms or RoomsResult, optional
        Segmentation to walk through (default: :func:`indoortopo.topology.jobs.rooms_job`).
    access_points : array_like (k, 2) of map (x, y), or point GeoDataFrame, optional
        Access point positions.  Default: one at the representative point of
        rooms chosen by :func:`place_access_points`.
    n_access_points : int, optional
        Number of access points to place (default one per ``rooms_per_ap`` rooms).
    rooms_per_ap : int
    tx_power : float
        RSSI at 1 m (dBm).
    path_loss_exponent : float
    wall_db : float
        Attenuation per wall crossed (dB, >= 0).
    shadowing_db : float
        Standard deviation of the log-normal shadowing (dB, >= 0).
    threshold : float
        Detection threshold (dBm): weaker readings are not heard.
    n_tracks : int, optional
        Survey tracks (default: twice the number of rooms, at least 10).
    rooms_per_track, points_per_room : int
        Rooms each track visits and measurement points per visit.
    step : float
        Distance between consecutive points of a track (map units).
    missing : float or None
        Sentinel written for "not heard" in :attr:`SimulatedSurvey.layers`
        (None: NULL).
    seed : int
    progress : callable, optional

    Returns
    -------
    SimulatedSurvey
    """
    from ..topology.jobs import RoomsResult, rooms_job  # lazy: jobs loads the rooms stage; only without rooms given
    if not isinstance(plan, Floorplan):
        raise ArgumentError(f"plan must be an indoortopo.io.Floorplan (read_floorplan or "
                            f"floorplan_from_array), got {type(plan).__name__}")
    for name, value, lo, hi in (("tx_power", tx_power, -150, 30), ("path_loss_exponent", path_loss_exponent, 0, 10),
                                ("wall_db", wall_db, 0, 100), ("shadowing_db", shadowing_db, 0, 50),
                                ("threshold", threshold, -200, 0), ("step", step, None, None)):
        _check_number(name, value, low=lo, high=hi)
    if step <= 0:
        raise ArgumentError(f"step must be a positive distance, got {step!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ArgumentError(f"seed must be an integer >= 0, got {seed!r}")
    rooms_per_track = _check_count("rooms_per_track", rooms_per_track)
    points_per_room = _check_count("points_per_room", points_per_room)
    if missing is not None:
        _check_number("missing", missing)
        if -200 < missing <= 0 and missing >= threshold:
            raise ArgumentError(f"missing={missing!r} could be a real reading (threshold {threshold}); "
                                "use a value below the threshold or a positive one such as 100")
    prog = Progress(progress)
    if rooms is None:
        prog(0.0, "segmenting rooms")
        rooms = rooms_job(plan, progress=prog.sub(0.0, 0.5)).rooms
    elif isinstance(rooms, RoomsResult):
        rooms = rooms.rooms
    if not hasattr(rooms, "labels") or rooms.labels.shape != plan.shape:
        raise ArgumentError("rooms must be the Rooms (or RoomsResult) of this plan")
    if rooms.count < 1:
        raise ArgumentError("the plan has no room to survey")
    n_tracks = max(10, 2 * rooms.count) if n_tracks is None else _check_count("n_tracks", n_tracks)
    rng = np.random.default_rng(seed)
    t = plan.transform
    px_w, px_h = plan.pixel_size
    px = math.sqrt(abs(t.a * t.e - t.b * t.d))
    crs = local_crs(plan.crs, t)
    if access_points is None:
        ap_rooms = place_access_points(rooms, n=n_access_points, rooms_per_ap=rooms_per_ap, seed=seed)
        ap_rc = rooms.rep[ap_rooms - 1].astype(float) + 0.5
    else:
        if isinstance(access_points, gpd.GeoDataFrame):
            if not (access_points.geom_type == "Point").all():
                raise ArgumentError("access_points must be points")
            xy = np.column_stack([access_points.geometry.x, access_points.geometry.y])
        else:
            xy = np.asarray(access_points, dtype=float)
            if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) == 0:
                raise ArgumentError(f"access_points must be (k, 2) map positions, got shape {xy.shape}")
        ap_rc = _map_to_pixel(t, xy)
        outside = ((ap_rc < 0) | (ap_rc >= np.array(plan.shape))).any(axis=1)
        if outside.any():
            bad = xy[outside][0]
            raise ArgumentError(f"access point {int(np.flatnonzero(outside)[0]) + 1} at ({coord(bad[0])}, {coord(bad[1])}) "
                                "is outside the plan; give positions in the plan's CRS")
        r, c = np.floor(ap_rc).astype(int).T
        ap_rooms = rooms.labels[r, c].astype(np.int64)
    prog(0.5, f"walking {n_tracks} survey tracks")
    tr = _tracks(rooms, n_tracks, rooms_per_track, points_per_room, step / px, rng)
    pts_rc = tr[:, 3:5]
    prog(0.7, f"counting walls between {len(tr)} points and {len(ap_rc)} access points")
    walls = np.stack([count_walls(plan.free, a, pts_rc) for a in ap_rc], axis=1)
    scale = np.array([px_h, px_w])
    dist = np.hypot(*((pts_rc[:, None, :] - ap_rc[None, :, :]) * scale).transpose(2, 0, 1))
    rssi = (tx_power - 10 * path_loss_exponent * np.log10(np.maximum(dist, 1.0)) - wall_db * walls
            + rng.normal(0.0, shadowing_db, size=walls.shape)) if shadowing_db > 0 else \
        (tx_power - 10 * path_loss_exponent * np.log10(np.maximum(dist, 1.0)) - wall_db * walls)
    rssi = np.round(rssi)
    rssi[rssi < threshold] = np.nan
    width = max(3, len(str(len(ap_rc))))
    names = tuple(f"ap_{k + 1:0{width}d}" for k in range(len(ap_rc)))
    xy = pixel_to_map(t, pts_rc)
    fp = Fingerprints(
        rssi=rssi, access_points=names, ids=np.arange(1, len(tr) + 1, dtype=np.int64), xy=xy, crs=crs,
        track=tr[:, 0].astype(np.int64) + 1,
        attributes=pd.DataFrame({"seq": tr[:, 1].astype(np.int64), "sim_room": tr[:, 2].astype(np.int64)}),
        source=f"simulated survey on {plan.source} (seed {seed})")
    ap_xy = pixel_to_map(t, ap_rc)
    aps = gpd.GeoDataFrame({"ap_id": list(names), "room_id": np.asarray(ap_rooms, dtype=np.int64)},
                           geometry=[Point(p) for p in ap_xy], crs=crs)
    params = {"seed": int(seed), "tx_power": float(tx_power), "path_loss_exponent": float(path_loss_exponent),
              "wall_db": float(wall_db), "shadowing_db": float(shadowing_db), "threshold": float(threshold),
              "n_tracks": n_tracks, "rooms_per_track": rooms_per_track, "points_per_room": points_per_room,
              "step": float(step), "n_access_points": len(names), "missing": missing}
    prog(1.0, f"{len(fp)} fingerprints on {n_tracks} tracks, {len(names)} access points")
    return SimulatedSurvey(fingerprints=fp, access_points=aps, walls=walls, rooms=rooms, plan=plan,
                           parameters=params)
