"""RSSI features and the classifiers by name (private; pickled inside saved models)."""

import math

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin

from .._validate import choice
from ..errors import ArgumentError

__all__ = []

#: RSSI representations (Torres-Sospedra et al. 2015); ``floor`` is the not-heard value.
from ._names import CLASSIFIER_NAMES, SCALINGS  # noqa: F401  (re-exported)


class RSSIFeatures(TransformerMixin, BaseEstimator):
    """Fill not-heard access points and rescale RSSI (dBm) for a classifier.

    NaN (not heard) and values below ``floor`` become ``floor``; then
    ``positive`` = RSSI - floor (0 = not heard), ``powed`` = (positive /
    -floor) ** e, ``exponential`` = exp(positive / 24) / exp(-floor / 24),
    ``none`` keeps dBm.
    """

    def __init__(self, floor=-110.0, scaling="positive"):
        self.floor = floor
        self.scaling = scaling

    def fit(self, X, y=None):
        X = np.asarray(X, dtype=float)
        self.n_features_in_ = X.shape[1]
        return self

    def transform(self, X):
        X = np.asarray(X, dtype=float)
        f = float(self.floor)
        X = np.where(np.isnan(X), f, np.maximum(X, f))
        if self.scaling == "none":
            return X
        pos = X - f
        if self.scaling == "positive":
            return pos
        if self.scaling == "powed":
            return (pos / -f) ** math.e
        return np.exp(pos / 24.0) / math.exp(-f / 24.0)


def _knn(seed, n_train, **kw):
    from sklearn.neighbors import KNeighborsClassifier
    kw.setdefault("n_neighbors", 5)
    kw.setdefault("weights", "distance")
    kw["n_neighbors"] = max(1, min(int(kw["n_neighbors"]), n_train))
    return KNeighborsClassifier(**kw)


def _rf(seed, n_train, **kw):
    from sklearn.ensemble import RandomForestClassifier
    kw.setdefault("n_estimators", 200)
    kw.setdefault("random_state", seed)
    kw.setdefault("n_jobs", 1)
    return RandomForestClassifier(**kw)


def _extra(seed, n_train, **kw):
    from sklearn.ensemble import ExtraTreesClassifier
    kw.setdefault("n_estimators", 200)
    kw.setdefault("random_state", seed)
    kw.setdefault("n_jobs", 1)
    return ExtraTreesClassifier(**kw)


def _logreg(seed, n_train, **kw):
    from sklearn.linear_model import LogisticRegression
    kw.setdefault("max_iter", 2000)
    return LogisticRegression(**kw)


def _lda(seed, n_train, **kw):
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
    return LinearDiscriminantAnalysis(**kw)


def _nb(seed, n_train, **kw):
    from sklearn.naive_bayes import GaussianNB
    return GaussianNB(**kw)


def _hgb(seed, n_train, **kw):
    from sklearn.ensemble import HistGradientBoostingClassifier
    kw.setdefault("random_state", seed)
    return HistGradientBoostingClassifier(**kw)


#: Classifier names -> factory(seed, n_train, **options).
CLASSIFIERS = {"knn": _knn, "rf": _rf, "extratrees": _extra, "logreg": _logreg,
               "lda": _lda, "nb": _nb, "hgb": _hgb}
if set(CLASSIFIERS) != set(CLASSIFIER_NAMES):  # pragma: no cover - a developer's slip
    raise ImportError("CLASSIFIERS and _names.CLASSIFIER_NAMES disagree")



def check_classifier(classifier):
    """Name of ``classifier`` (a name from CLASSIFIERS or a scikit-learn classifier)."""
    if isinstance(classifier, str):
        return choice(classifier, tuple(CLASSIFIERS), "classifier")
    if hasattr(classifier, "fit") and hasattr(classifier, "predict_proba"):
        return type(classifier).__name__
    raise ArgumentError(
        f"classifier must be one of {', '.join(map(repr, CLASSIFIERS))} or a scikit-learn "
        f"classifier with predict_proba, got {classifier!r}")


def make_pipeline(classifier, *, floor, scaling, seed, n_train, options=None):
    """A fresh pipeline RSSIFeatures -> classifier."""
    from sklearn.base import clone
    from sklearn.pipeline import Pipeline
    if isinstance(classifier, str):
        est = CLASSIFIERS[classifier](seed, n_train, **dict(options or {}))
    else:
        est = clone(classifier)
    return Pipeline([("rssi", RSSIFeatures(floor=floor, scaling=scaling)), ("classifier", est)])
