"""Trained room models (saved and loaded through :mod:`indoortopo.io`) and their predictions.

Part of :mod:`indoortopo.positioning`, which re-exports the public names.
"""

import platform
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd
import geopandas as gpd
from shapely.geometry import Point

from .. import __version__ as _indoortopo_version
from .. import io
from ..errors import ArgumentError, FormatError
from . import MODEL_FORMAT  # one tag, defined in the light __init__
from .fingerprints import AccessPointMismatchError, Fingerprints, _readonly
from .rooms import RoomsLayer, _points_in_crs

__all__ = ["RoomModel", "load_model", "Prediction", "predict_rooms"]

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
