"""Training a room classifier with grouped cross-validation and baselines (scikit-learn).

Part of :mod:`indoortopo.positioning`, which re-exports the public names.

Examples
--------
>>> import numpy as np, pandas as pd, geopandas as gpd
>>> from shapely.geometry import box
>>> from indoortopo.positioning import fingerprints_from_frame, label_fingerprints, rooms_layer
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
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd
import geopandas as gpd
from shapely.geometry import Point

from .._validate import Progress, choice
from ..errors import ArgumentError, FormatError
from ._features import SCALINGS, RSSIFeatures, check_classifier, make_pipeline
from ._names import CV_GROUPS
from .fingerprints import _readonly
from .rooms import LabelledFingerprints, label_fingerprints, _points_in_crs, _room_at
from .validation import Baseline, Scores, cv_groups, grouped_folds, room_scores
from .model import RoomModel, _versions

__all__ = ["TrainingResult", "train_room_classifier"]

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
