"""Honest validation: cross-validation groups (survey tracks, location clusters), grouped
folds, room scores and the baselines.

Part of :mod:`indoortopo.positioning`, which re-exports the public names.
"""

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .._validate import choice
from ..errors import ArgumentError
from ._names import CV_GROUPS
from .fingerprints import _readonly
from .rooms import _pairs

__all__ = ["cv_groups", "grouped_folds", "Scores", "room_scores", "Baseline"]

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
