"""Room-level Wi-Fi positioning: which room is a fingerprint from?

Metre-level positioning from Wi-Fi signal strengths is ambiguous indoors,
but most indoor services only need the *room*: a classification problem with
the extracted rooms as classes.  This module gives the whole workflow:

* **Fingerprints** -- :func:`read_fingerprints` / :func:`fingerprints_from_frame`
  read survey measurements: a point layer or CSV in *wide* format (one field
  per access point, RSSI in dBm) or *long* format (point id, access point id,
  RSSI).  Not-heard access points are NULL or a sentinel (``missing=100`` as in
  UJIIndoorLoc, or -110 ...); inside, they are NaN.
* **Labels** -- :func:`label_fingerprints` joins the points with a room layer
  (:func:`read_rooms`: the ``rooms`` layer of ``indoortopo rooms`` and its
  ``adjacency`` layer).  Points outside every room are *reported*
  (:class:`OutsideRoomsWarning`, ``LabelledFingerprints.outside``), not
  dropped silently.
* **Training and honest validation** -- :func:`train_room_classifier`:
  scikit-learn classifiers by name (:data:`CLASSIFIERS`; k-nearest neighbours
  by default), not-heard values and RSSI scaling (:data:`SCALINGS`),
  cross-validation *grouped* by survey track or by location cluster
  (:func:`cv_groups`, :func:`grouped_folds`) so that neighbouring samples
  never sit on both sides of a split.  Scores (:func:`room_scores`): room
  accuracy, balanced accuracy, per-room precision/recall, confusion matrix
  and the share of errors that land in a room adjacent through a door.
* **Baselines** -- the same classifier with grid cells of the rooms' mean
  size as classes, and the nearest-fingerprint position estimate (mean of the
  k nearest survey positions in signal space) mapped to its room.
* **Prediction** -- :func:`predict_rooms` / :meth:`RoomModel.predict`: room,
  probability and runner-up per fingerprint, as a point layer, and counts per
  room (:attr:`Prediction.counts_layer`) ready for the hot-spot statistics.
* **Models** -- :meth:`RoomModel.save` / :func:`load_model` (joblib).  A model
  records its access point list, the room layer it was trained on (path,
  SHA-256, room ids, geometry) and the library versions, and refuses
  fingerprints with other access points (:class:`AccessPointMismatchError`).
* The HTML report (:func:`indoortopo.positioning.report.write_report`) and the
  simulator (:mod:`indoortopo.positioning.simulate`) live in submodules.

Modules: :mod:`~indoortopo.positioning.fingerprints`,
:mod:`~indoortopo.positioning.rooms` (room layer, labels),
:mod:`~indoortopo.positioning.validation` (groups, folds, scores, baselines),
:mod:`~indoortopo.positioning.training`, :mod:`~indoortopo.positioning.model`
(saved models, prediction), :mod:`~indoortopo.positioning.report`,
:mod:`~indoortopo.positioning.simulate`; the option names
(:data:`SCALINGS`, :data:`CV_GROUPS`, :data:`CLASSIFIER_NAMES`) come from a
scikit-learn-free module, so importing this package (the CLI's help, the QGIS
dialogs) does not load scikit-learn: the other public names load
their submodule on first use.  Saved models pickle
:class:`~indoortopo.positioning._features.RSSIFeatures` by that path, which
must not move.
"""

import importlib

from ._names import CLASSIFIER_NAMES, CV_GROUPS, SCALINGS

__all__ = [
    "CLASSIFIERS",
    "CLASSIFIER_NAMES",
    "SCALINGS",
    "CV_GROUPS",
    "MODEL_FORMAT",
    "AccessPointMismatchError",
    "OutsideRoomsWarning",
    "Fingerprints",
    "read_fingerprints",
    "fingerprints_from_frame",
    "RoomsLayer",
    "read_rooms",
    "rooms_layer",
    "LabelledFingerprints",
    "label_fingerprints",
    "cv_groups",
    "grouped_folds",
    "Scores",
    "room_scores",
    "Baseline",
    "TrainingResult",
    "train_room_classifier",
    "RoomModel",
    "load_model",
    "Prediction",
    "predict_rooms",
]

#: Tag of the dictionary stored in a ``.joblib`` model file.
MODEL_FORMAT = "indoortopo.positioning.RoomModel/1"


#: Submodule of every name loaded on first use (they load scikit-learn, pandas and geopandas).
_HOMES = {
    **dict.fromkeys(["AccessPointMismatchError", "OutsideRoomsWarning", "Fingerprints", "read_fingerprints",
                     "fingerprints_from_frame"], "fingerprints"),
    **dict.fromkeys(["RoomsLayer", "read_rooms", "rooms_layer", "LabelledFingerprints", "label_fingerprints"],
                    "rooms"),
    **dict.fromkeys(["cv_groups", "grouped_folds", "Scores", "room_scores", "Baseline"], "validation"),
    **dict.fromkeys(["RoomModel", "load_model", "Prediction", "predict_rooms"], "model"),
    **dict.fromkeys(["TrainingResult", "train_room_classifier"], "training"),
    **dict.fromkeys(["CLASSIFIERS", "RSSIFeatures"], "_features"),
}


def __getattr__(name):
    """The names of :data:`_HOMES`, from their submodule on first use (start-up time of the CLI and QGIS)."""
    module = _HOMES.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)  # lazy: scikit-learn on use
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
