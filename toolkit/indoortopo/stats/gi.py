"""Getis-Ord Gi* hot spots over rooms: :func:`local_gi`."""

from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError
from ._pysal import _quiet_libpysal, G_Local
from .inputs import _readonly
from .significance import (
    _binary,
    _check_p_values,
    _check_stats_options,
    _conditional_p,
    _fill,
    _positions,
    _prepare,
    _resolve_permutations,
    _warn_unreachable,
    gi_bins,
)


@dataclass(frozen=True, eq=False)
class LocalGi:
    """Local Getis-Ord Gi* per room.

    Attributes
    ----------
    ids : numpy.ndarray, shape (n,)
        Room ids (``w.id_order``).
    g : numpy.ndarray, shape (n,)
        Gi* statistic (share of the total in the room and its neighbours).
    z : numpy.ndarray, shape (n,)
        Analytical z-score (esda ``Zs``); > 0 hotter than average.
    p_norm : numpy.ndarray, shape (n,)
        Two-sided analytical p-value of ``z``.
    p_sim : numpy.ndarray, shape (n,)
        Conditional-permutation pseudo p-value (esda ``p_sim``, one-sided; the
        room's own value held fixed); NaN without permutations.
    p : numpy.ndarray, shape (n,)
        The two-sided p-value used for ``bin`` (see ``p_values``).
    bin : numpy.ndarray of int8, shape (n,)
        Gi_Bin, -3..3.
    island : numpy.ndarray of bool, shape (n,)
    permutations, seed : int
    fdr : bool
    p_values : {"normal", "permutation"}
    """

    ids: np.ndarray
    g: np.ndarray
    z: np.ndarray
    p_norm: np.ndarray
    p_sim: np.ndarray
    p: np.ndarray
    bin: np.ndarray
    island: np.ndarray
    permutations: int
    seed: int
    fdr: bool
    p_values: str

    def hot(self, level=2):
        """Ids of hot spots with ``Gi_Bin >= level`` (2 = 95 % confidence)."""
        return self.ids[self.bin >= level]

    def cold(self, level=2):
        """Ids of cold spots with ``Gi_Bin <= -level``."""
        return self.ids[self.bin <= -level]


def local_gi(values, w, *, permutations=None, seed=0, fdr=False, p_values="normal"):
    """Local Getis-Ord Gi* (``star=True``) with z-scores, p-values and Gi_Bin.

    Parameters
    ----------
    values : RoomValues or array_like, shape (n,)
        Non-negative values (an array is in ``w.id_order``).
    w : libpysal.weights.W
        Spatial weights (not modified; Gi* uses them as binary weights with
        each room's own value included).
    permutations : int, optional
        Conditional permutations for ``p_sim`` (0: analytical only).  None
        (the default): 999, or with ``p_values="permutation"`` and ``fdr``
        enough for the 99 % class (at most :data:`MAX_AUTO_PERMUTATIONS`).
    seed : int
        Seed of the permutations (same seed, same p-values).
    fdr : bool
        Benjamini-Hochberg False Discovery Rate correction of Gi_Bin.
    p_values : {"normal", "permutation"}
        p-value behind Gi_Bin: the normal p-value of the z-score (the
        default, as ArcGIS's Gi_Bin) or the two-sided permutation p-value
        ``min(1, 2 * p_sim)``.

    Returns
    -------
    LocalGi

    Raises
    ------
    ArgumentError
        With ``p_values="permutation"`` and ``fdr``, when ``permutations`` is
        too small for any room to be significant (the message gives the number
        needed).

    Notes
    -----
    ``z`` is ``(sum_j w_ij x_j - xbar W_i) / (s sqrt((n S_1i - W_i^2) / (n - 1)))``
    over the room and its neighbours (Ord & Getis 1995, eq. 14), its normal
    p-value two-sided.  The permutation p-value holds the room's own value
    fixed and shuffles its neighbours (conditional randomisation, Anselin
    1995), so it tests the neighbours only: a busy dead-end room beside a
    quiet corridor is not significant by it.

    References
    ----------
    .. [1] Ord, J. K., Getis, A. (1995). Local spatial autocorrelation statistics:
       distributional issues and an application. Geographical Analysis 27(4),
       286-306. https://doi.org/10.1111/j.1538-4632.1995.tb00912.x

    Examples
    --------
    A 6 x 6 block of rooms (rook contiguity) with four busy rooms in the middle:

    >>> from libpysal.weights import lat2W
    >>> y = [30.0 if i in (14, 15, 20, 21) else 1.0 for i in range(36)]
    >>> gi = local_gi(y, lat2W(6, 6), seed=1)
    >>> bool((gi.bin[[14, 15, 20, 21]] > 0).all()), gi.bin[[0, 5, 30, 35]].tolist()
    (True, [0, 0, 0, 0])
    """
    permutations, seed = _check_stats_options(permutations, seed)
    _check_p_values(p_values)
    if p_values == "permutation" and permutations == 0:
        raise ArgumentError("p_values='permutation' needs permutations > 0; use p_values='normal' "
                            "for analytical p-values only")
    y, ids, island, sub, ys = _prepare(values, w)
    if (ys < 0).any():
        raise ArgumentError("Gi* needs non-negative values (counts, rates, amounts); shift or "
                            "choose another field")
    if ys.sum() <= 0:
        raise ArgumentError("all values are 0 in the connected rooms; Gi* has nothing to compare")
    if np.ptp(ys) == 0:
        raise ArgumentError("all rooms have the same value; there is no hot or cold spot to find")
    by_perm = p_values == "permutation"
    permutations, short = _resolve_permutations(
        permutations, len(ys), fdr and by_perm, what="Gi* with permutation p-values",
        levels=(0.01, 0.05))  # the 99 % and 95 % classes
    _warn_unreachable(short, permutations, len(ys), "Gi* with permutation p-values")
    binary = _binary(sub)
    with _quiet_libpysal():
        g = G_Local(ys, binary, transform="B", permutations=0, star=True, n_jobs=1)
    z = np.asarray(g.Zs, dtype=float)
    p_norm = np.minimum(1.0, 2.0 * np.asarray(g.p_norm, dtype=float))
    if permutations:
        nbs, wts = _positions(binary)
        p_sim, _, _ = _conditional_p(ys, nbs, wts, np.ones(len(ys)), permutations, seed)
    else:
        p_sim = np.full(len(ys), np.nan)
    # A room whose neighbourhood (itself included) holds every room has the
    # global total as its local total: it cannot differ from the average, and
    # esda's z is 0/0.  Give it the defined "nothing to see" result.
    whole = ~np.isfinite(z)
    z[whole] = 0.0
    p_norm[whole] = 1.0
    p_sim[whole] = 1.0
    p = np.minimum(1.0, 2.0 * p_sim) if by_perm else p_norm
    bins = gi_bins(z, p, fdr=fdr)
    return LocalGi(ids=_readonly(ids), g=_fill(island, g.Gs, 0.0), z=_fill(island, z, 0.0),
                   p_norm=_fill(island, p_norm, 1.0), p_sim=_fill(island, p_sim, 1.0),
                   p=_fill(island, p, 1.0), bin=_fill(island, bins, 0, np.int8),
                   island=_readonly(island), permutations=permutations, seed=seed, fdr=bool(fdr),
                   p_values=p_values)
