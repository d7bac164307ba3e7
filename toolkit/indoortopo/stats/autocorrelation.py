"""Spatial autocorrelation over rooms: LISA (:func:`local_moran`), Moran's I and Geary's C (:func:`global_autocorrelation`)."""

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import ArgumentError
from ._pysal import _quiet_libpysal, _seeded, esda
from .inputs import _readonly
from .significance import (
    _binary,
    _check_p_values,
    _check_stats_options,
    _conditional_p,
    _copy_w,
    _fill,
    _positions,
    _prepare,
    _resolve_permutations,
    _warn_unreachable,
    fdr_cutoff,
    format_p,
    MAX_AUTO_PERMUTATIONS,
    permutations_needed,
)


#: LISA quadrant codes of esda (``Moran_Local.q``) -> labels.
_QUADRANTS = {1: "HH", 2: "LH", 3: "LL", 4: "HL"}


@dataclass(frozen=True, eq=False)
class LocalMoran:
    """Local Moran's I (LISA) per room.

    Attributes
    ----------
    ids : numpy.ndarray, shape (n,)
    I : numpy.ndarray, shape (n,)
        Local Moran's I (esda ``Is``).
    z_sim : numpy.ndarray, shape (n,)
        z-score of I against its permutation distribution.
    p_sim : numpy.ndarray, shape (n,)
        Permutation pseudo p-value (esda, one-sided).
    p : numpy.ndarray, shape (n,)
        Two-sided ``min(1, 2 * p_sim)`` used for significance.
    quadrant : numpy.ndarray of str, shape (n,)
        ``HH`` (high value, high neighbours), ``LL``, ``HL`` (high among low:
        an outlier), ``LH``; ``island`` for islands.
    significant : numpy.ndarray of bool, shape (n,)
    cluster : numpy.ndarray of str, shape (n,)
        ``quadrant`` where significant, ``ns`` (not significant) elsewhere,
        ``island`` for islands.
    z : numpy.ndarray, shape (n,)
        Standardised values (for the Moran scatter plot; 0 for islands).
    lag : numpy.ndarray, shape (n,)
        Row-standardised spatial lag of ``z`` (0 for islands).
    alpha : float
    permutations, seed : int
    fdr : bool
    transform : str
    """

    ids: np.ndarray
    I: np.ndarray  # noqa: E741
    z_sim: np.ndarray
    p_sim: np.ndarray
    p: np.ndarray
    quadrant: np.ndarray
    significant: np.ndarray
    cluster: np.ndarray
    z: np.ndarray
    lag: np.ndarray
    island: np.ndarray
    alpha: float
    permutations: int
    seed: int
    fdr: bool
    transform: str

    def counts(self):
        """Number of rooms per cluster class, as a dict."""
        return {c: int((self.cluster == c).sum()) for c in ("HH", "LL", "HL", "LH", "ns", "island")}


def _check_alpha(alpha):
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float, np.number)) or not 0 < alpha < 1:
        raise ArgumentError(f"alpha must be between 0 and 1 (0.05 is usual), got {alpha!r}")
    return float(alpha)


def local_moran(values, w, *, permutations=None, seed=0, fdr=False, alpha=0.05):
    """Local Moran's I (LISA) with quadrants HH/LL/HL/LH and significance.

    Parameters
    ----------
    values : RoomValues or array_like, shape (n,)
    w : libpysal.weights.W
        Used with its own ``transform`` (row-standardised or binary); not
        modified.
    permutations : int, optional
        Conditional permutations (> 0).  None (the default): 999, or with
        ``fdr`` enough for the best room to pass the FDR threshold at
        ``alpha`` (at most :data:`MAX_AUTO_PERMUTATIONS`).
    seed : int
    fdr : bool
        Benjamini-Hochberg correction of the significance.
    alpha : float
        Two-sided significance level (default 0.05).

    Returns
    -------
    LocalMoran

    Examples
    --------
    >>> from libpysal.weights import lat2W
    >>> y = [30.0 if i in (14, 15, 20, 21) else 1.0 for i in range(36)]
    >>> lisa = local_moran(y, lat2W(6, 6), permutations=999, seed=1)
    >>> lisa.quadrant[[14, 15, 0]].tolist(), lisa.cluster[[14, 15, 0]].tolist()
    (['HH', 'HH', 'LL'], ['HH', 'HH', 'ns'])
    """
    permutations, seed = _check_stats_options(permutations, seed)
    if permutations == 0:
        raise ArgumentError("local_moran needs permutations > 0 for its p-values (999 is usual)")
    alpha = _check_alpha(alpha)
    y, ids, island, sub, ys = _prepare(values, w)
    if np.ptp(ys) == 0:
        raise ArgumentError("all rooms have the same value; LISA has nothing to compare")
    if permutations is None:
        try:
            permutations, _ = _resolve_permutations(None, len(ys), fdr, what="LISA",
                                                    levels=(alpha,))
        except ArgumentError:
            permutations = MAX_AUTO_PERMUTATIONS  # the warning below says what is missing
    transform = str(w.transform).lower()
    if transform not in ("r", "b"):
        transform = "r"
    with _quiet_libpysal():
        lm = esda.Moran_Local(ys, sub, transformation=transform, permutations=0, n_jobs=1)
        tw = _binary(sub) if transform == "b" else _copy_w(sub)
        tw.transform = transform
    zs_esda = np.asarray(lm.z, dtype=float)
    nbs, wts = _positions(tw)
    scale = (len(ys) - 1) / float((zs_esda ** 2).sum())  # esda's Is = scale * z_i * lag_i
    p_sim, mean, std = _conditional_p(zs_esda, nbs, wts, zs_esda * scale, permutations, seed)
    with np.errstate(divide="ignore", invalid="ignore"):
        z_sim = np.where(std > 0, (np.asarray(lm.Is) - mean) / std, 0.0)
    p = np.minimum(1.0, 2.0 * p_sim)
    if fdr and permutations < permutations_needed(len(ys), alpha):
        _warn_unreachable([alpha], permutations, len(ys), "LISA")
    cut = fdr_cutoff(p, alpha) if fdr else alpha
    sig = p <= cut
    quad = np.array([_QUADRANTS.get(int(q), "ns") for q in lm.q], dtype=object)
    cluster = np.where(sig, quad, "ns").astype(object)
    zs = zs_esda
    rs = _binary(sub)
    with _quiet_libpysal():
        rs.transform = "r"
    lag = rs.sparse @ zs
    isl = lambda a, fill, dt=float: _fill(island, a, fill, dt)  # noqa: E731
    return LocalMoran(ids=_readonly(ids), I=isl(lm.Is, 0.0), z_sim=isl(z_sim, 0.0),
                      p_sim=isl(p_sim, 1.0), p=isl(p, 1.0),
                      quadrant=isl(quad, "island", object), significant=isl(sig, False, bool),
                      cluster=isl(cluster, "island", object), z=isl(zs, 0.0), lag=isl(lag, 0.0),
                      island=_readonly(island), alpha=alpha, permutations=permutations, seed=seed,
                      fdr=bool(fdr), transform=transform)


@dataclass(frozen=True, eq=False)
class GlobalAutocorrelation:
    """Global Moran's I and Geary's C over the rooms.

    Attributes
    ----------
    n : int
        Rooms used (islands excluded).
    moran_i, moran_ei : float
        Moran's I and its expectation under no autocorrelation, -1/(n-1).
    moran_z, moran_p_norm : float
        z-score and two-sided analytical p-value (normality assumption).
    moran_p_sim : float
        Permutation pseudo p-value (esda, one-sided); NaN without permutations.
    geary_c, geary_ec : float
        Geary's C and its expectation, 1.
    geary_z, geary_p_norm : float
        z-score and two-sided analytical p-value.
    geary_p_sim : float
    permutations, seed : int
    transform : str
    alpha : float
    p_values : {"normal", "permutation"}
        Which two-sided p-value :attr:`moran_p`, :attr:`geary_p` and the
        interpretation use (permutation: ``min(1, 2 * p_sim)``; normal when
        there are no permutations).
    """

    n: int
    moran_i: float
    moran_ei: float
    moran_z: float
    moran_p_norm: float
    moran_p_sim: float
    geary_c: float
    geary_ec: float
    geary_z: float
    geary_p_norm: float
    geary_p_sim: float
    permutations: int
    seed: int
    transform: str
    alpha: float = 0.05
    p_values: str = "normal"

    def _p(self, which):
        sim = getattr(self, f"{which}_p_sim")
        if self.p_values == "permutation" and sim == sim:
            return min(1.0, 2.0 * sim)
        return getattr(self, f"{which}_p_norm")

    @property
    def p_kind(self):
        """Words for the p-value quoted: ``normal`` or ``permutations``."""
        return ("permutations" if self.p_values == "permutation" and self.moran_p_sim == self.moran_p_sim
                else "normal")

    @property
    def moran_p(self):
        """Two-sided p-value used in the interpretation (see ``p_values``)."""
        return self._p("moran")

    @property
    def geary_p(self):
        """Two-sided p-value used in the interpretation (see ``p_values``)."""
        return self._p("geary")

    def interpretation(self):
        """The global statistics in plain words (a list of sentences)."""
        a = self.alpha
        out = []
        conf = f"{100 * (1 - a):.0f} %"
        mp = f"two-sided {self.p_kind} p = {format_p(self.moran_p)}"
        gp = f"two-sided {self.p_kind} p = {format_p(self.geary_p)}"
        if self.moran_p <= a:
            if self.moran_i > self.moran_ei:
                out.append(f"Moran's I = {self.moran_i:.3f} ({mp}): the pattern is "
                           "clustered -- rooms with high values tend to be joined to rooms with high "
                           "values, and quiet rooms to quiet rooms, more than chance would give "
                           f"(significant at {conf}).")
            else:
                out.append(f"Moran's I = {self.moran_i:.3f} ({mp}): the pattern is "
                           "dispersed, like a checkerboard -- busy rooms tend to be next to quiet "
                           f"rooms (significant at {conf}).")
        else:
            out.append(f"Moran's I = {self.moran_i:.3f} ({mp}): no evidence of "
                       "clustering -- the values look as if they were spread at random over the "
                       f"rooms (not significant at {conf}).")
        if self.geary_p <= a:
            kind = ("similar values next to each other (positive autocorrelation)"
                    if self.geary_c < self.geary_ec else
                    "neighbouring rooms differing more than chance (negative autocorrelation)")
            out.append(f"Geary's C = {self.geary_c:.3f} ({gp}), which is "
                       f"{'below' if self.geary_c < 1 else 'above'} 1: {kind}.")
        else:
            out.append(f"Geary's C = {self.geary_c:.3f} ({gp}): close enough to 1 "
                       "to be chance -- neighbours are neither clearly alike nor clearly different.")
        return out

    def as_dict(self):
        """The fields as a JSON-friendly dict (NaN -> None)."""
        d = {}
        for k in self.__dataclass_fields__:
            v = getattr(self, k)
            if isinstance(v, float) and v != v:
                v = None
            d[k] = v
        for k in ("moran_p", "geary_p"):
            v = getattr(self, k)
            d[k] = None if v != v else v
        return d

    def table(self):
        """One row per statistic: statistic, value, expected, z, p_norm, p_sim (one-sided), p, p_values.

        ``p`` is the two-sided p-value the interpretation quotes, ``p_values``
        which one it is (``normal`` or ``permutations``).
        """
        return pd.DataFrame({
            "statistic": ["Moran's I", "Geary's C"],
            "value": [self.moran_i, self.geary_c],
            "expected": [self.moran_ei, self.geary_ec],
            "z": [self.moran_z, self.geary_z],
            "p_norm": [self.moran_p_norm, self.geary_p_norm],
            "p_sim": [self.moran_p_sim, self.geary_p_sim],
            "p": [self.moran_p, self.geary_p],
            "p_values": [self.p_kind] * 2,
            "n": [self.n, self.n],
            "permutations": [self.permutations] * 2,
            "seed": [self.seed] * 2,
            "weights": [self.transform] * 2,
        })


def global_autocorrelation(values, w, *, permutations=999, seed=0, alpha=0.05, p_values="normal"):
    """Global Moran's I and Geary's C with analytical and permutation p-values.

    Parameters
    ----------
    values : RoomValues or array_like, shape (n,)
    w : libpysal.weights.W
        Used with its own ``transform``; not modified.
    permutations : int
        Random permutations for the pseudo p-values (0: analytical only).
    seed : int
        Seed (numpy's global generator is seeded for esda and restored after).
    alpha : float
        Level used by :meth:`GlobalAutocorrelation.interpretation`.
    p_values : {"normal", "permutation"}
        Which p-value the interpretation quotes (two-sided either way).

    Returns
    -------
    GlobalAutocorrelation

    Examples
    --------
    >>> from libpysal.weights import lat2W
    >>> checker = [(r + c) % 2 for r in range(4) for c in range(4)]
    >>> g = global_autocorrelation(checker, lat2W(4, 4), permutations=99)
    >>> round(g.moran_i, 3), g.moran_p < 0.05, g.geary_c > 1
    (-1.0, True, True)
    """
    permutations, seed = _check_stats_options(permutations, seed, auto=False)
    alpha = _check_alpha(alpha)
    _check_p_values(p_values)
    y, ids, island, sub, ys = _prepare(values, w)
    if np.ptp(ys) == 0:
        raise ArgumentError("all rooms have the same value; Moran's I and Geary's C are undefined")
    transform = str(w.transform).lower()
    if transform not in ("r", "b"):
        transform = "r"
    with _quiet_libpysal(), _seeded(seed):
        m = esda.Moran(ys, sub, transformation=transform, permutations=permutations, two_tailed=True)
        c = esda.Geary(ys, sub, transformation=transform, permutations=permutations)
    nan = float("nan")
    return GlobalAutocorrelation(
        n=int(len(ys)), moran_i=float(m.I), moran_ei=float(m.EI), moran_z=float(m.z_norm),
        moran_p_norm=float(m.p_norm), moran_p_sim=float(m.p_sim) if permutations else nan,
        geary_c=float(c.C), geary_ec=float(c.EC), geary_z=float(c.z_norm),
        geary_p_norm=float(min(1.0, 2.0 * c.p_norm)),
        geary_p_sim=float(c.p_sim) if permutations else nan,
        permutations=permutations, seed=seed, transform=transform, alpha=alpha, p_values=p_values)
