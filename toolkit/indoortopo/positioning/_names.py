"""Names of the positioning options, importable without scikit-learn (for the CLI)."""

__all__ = ["SCALINGS", "CV_GROUPS", "CLASSIFIER_NAMES"]

#: RSSI scalings (see :class:`indoortopo.positioning.RSSIFeatures`).
SCALINGS = ("none", "positive", "powed", "exponential")

#: How cross-validation groups samples so neighbours do not leak into the test fold.
CV_GROUPS = ("track", "cluster", "none")

#: Classifiers by name, with a one-line description.
CLASSIFIER_NAMES = {
    "knn": "k-nearest neighbours (k=5, distance-weighted)",
    "rf": "random forest (200 trees)",
    "extratrees": "extremely randomised trees (200 trees)",
    "logreg": "logistic regression",
    "lda": "linear discriminant analysis",
    "nb": "Gaussian naive Bayes",
    "hgb": "histogram gradient boosting",
}
