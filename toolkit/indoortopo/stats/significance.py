"""p-values and their thresholds: permutations, conditional permutation p-values, Benjamini-Hochberg FDR, Gi_Bin."""

import math
import warnings

import numpy as np

from .._validate import choice
from ..errors import ArgumentError
from ._pysal import _quiet_libpysal, W
from .inputs import _readonly, StatsWarning
from .values import RoomValues


#: p-values behind Gi_Bin and the global interpretation.
P_VALUES = ("normal", "permutation")


#: Permutations when none are asked for and no FDR threshold needs more.
DEFAULT_PERMUTATIONS = 999


#: Most permutations chosen automatically (beyond: refused with the number needed).
MAX_AUTO_PERMUTATIONS = 99_999


#: Confidence levels of Gi_Bin: (bin, two-sided alpha).
_BIN_LEVELS = ((1, 0.10), (2, 0.05), (3, 0.01))


def fdr_cutoff(p, alpha):
    """Benjamini-Hochberg cut-off: the largest ``p_(k) <= alpha * k / m``, or -1 if none.

    A p-value is significant after FDR correction when ``p <= fdr_cutoff(p, alpha)``
    (the same rule as :func:`esda.fdr`).

    Examples
    --------
    >>> float(fdr_cutoff([0.001, 0.01, 0.03, 0.5], 0.05))
    0.03
    >>> float(fdr_cutoff([0.2, 0.5], 0.05))
    -1.0
    """
    p = np.sort(np.asarray(p, dtype=float).ravel())
    m = len(p)
    if m == 0:
        return -1.0
    ok = np.nonzero(p <= alpha * np.arange(1, m + 1) / m)[0]
    return float(p[ok[-1]]) if len(ok) else -1.0


def format_p(p):
    """A p-value as the report's tables print it (3 decimals; 3 digits below 0.001).

    >>> format_p(0.99178), format_p(0.0004321), format_p(6e-13)
    ('0.992', '0.000432', '6e-13')
    """
    p = float(p)
    return f"{p:.3g}" if abs(p) < 1e-3 and p != 0 else f"{p:.3f}"


def gi_bins(z, p, *, fdr=False):
    """Gi_Bin confidence classes: +-3/+-2/+-1 for p <= 0.01/0.05/0.10 (two-sided), else 0.

    Examples
    --------
    >>> gi_bins([3.0, -2.1, 1.7, 0.2], [0.003, 0.04, 0.09, 0.8]).tolist()
    [3, -2, 1, 0]
    """
    z = np.asarray(z, dtype=float)
    p = np.asarray(p, dtype=float)
    bins = np.zeros(len(z), dtype=np.int8)
    for level, alpha in _BIN_LEVELS:
        cut = fdr_cutoff(p, alpha) if fdr else alpha
        sig = p <= cut
        bins[sig] = (level * np.sign(z[sig])).astype(np.int8)
    return bins


def permutations_needed(n, alpha):
    """Fewest permutations whose smallest two-sided p-value passes FDR for the best of ``n``.

    With ``P`` permutations the smallest two-sided pseudo p-value is
    ``2 / (P + 1)``; the Benjamini-Hochberg threshold of the best-ranked of
    ``n`` tests at level ``alpha`` is ``alpha / n``.  Below this number no
    room can be significant after FDR correction, however extreme.

    Examples
    --------
    >>> permutations_needed(88, 0.05), permutations_needed(88, 0.01)
    (3519, 17599)
    """
    return max(1, int(math.ceil(2.0 * n / alpha - 1e-9)) - 1)


def _round_up(p):
    """Round a number of permutations up to ...999 (999, 3999, 17999)."""
    return int(math.ceil((p + 1) / 1000.0)) * 1000 - 1


def _resolve_permutations(permutations, n, fdr, *, what, levels):
    """The permutations to use, and whether FDR at ``levels`` can be reached.

    ``permutations=None`` picks :data:`DEFAULT_PERMUTATIONS`, or with FDR enough
    for the strictest level in ``levels`` (or the loosest, when the strictest
    needs more than :data:`MAX_AUTO_PERMUTATIONS`).  Returns ``(permutations,
    unreachable levels)``; raises when even the loosest level is unreachable.
    """
    levels = sorted(levels)  # strict first
    if permutations is not None:
        if not fdr:
            return permutations, []
        short = [a for a in levels if permutations < permutations_needed(n, a)]
        if short and short[-1] == levels[-1]:
            need = permutations_needed(n, levels[-1])
            raise ArgumentError(
                f"{what} with FDR over {n} rooms: with {permutations} permutations the smallest "
                f"two-sided p-value is {2.0 / (permutations + 1):.2g}, above the FDR threshold "
                f"{levels[-1] / n:.2g} of the best room at {levels[-1]:g}, so no room could ever "
                f"be significant; use at least {need} permutations (permutations= / "
                "--permutations / Permutations), leave the number to be chosen automatically, or "
                "use normal p-values (p_values='normal' / --p-values normal)")
        return permutations, short
    if not fdr:
        return DEFAULT_PERMUTATIONS, []
    for k, a in enumerate(levels):
        need = _round_up(max(DEFAULT_PERMUTATIONS, permutations_needed(n, a)))
        if need <= MAX_AUTO_PERMUTATIONS:
            return need, levels[:k]
    need = permutations_needed(n, levels[-1])
    raise ArgumentError(
        f"{what} with FDR over {n} rooms needs at least {need} permutations (more than the "
        f"{MAX_AUTO_PERMUTATIONS} chosen automatically); give permutations={need} "
        f"(--permutations {need}) if you can wait, or use normal p-values "
        "(p_values='normal' / --p-values normal)")


def _warn_unreachable(short, permutations, n, what):
    if short:
        need = permutations_needed(n, short[0])
        warnings.warn(
            f"{what}: with {permutations} permutations and FDR over {n} rooms no room can reach "
            f"the {100 * (1 - short[0]):.0f} % level (p <= {short[0]:g}); use at least {need} "
            "permutations for it", StatsWarning, stacklevel=3)


def _check_stats_options(permutations, seed, *, auto=True):
    if permutations is None and auto:
        pass
    elif isinstance(permutations, bool) or not isinstance(permutations, (int, np.integer)) \
            or permutations < 0:
        raise ArgumentError(f"permutations must be an integer >= 0 (999 is usual), got {permutations!r}")
    else:
        permutations = int(permutations)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ArgumentError(f"seed must be an integer >= 0, got {seed!r}")
    return permutations, int(seed)


def _check_p_values(p_values):
    choice(p_values, P_VALUES, "p_values")
    return p_values


def _prepare(values, w):
    """(y over w.id_order, ids, island mask, copy of w without islands, y without islands)."""
    if not isinstance(w, W):
        raise ArgumentError(f"w must be a libpysal.weights.W, got {type(w).__name__}")
    order = list(w.id_order)
    if isinstance(values, RoomValues):
        pos = {int(i): k for k, i in enumerate(values.ids)}
        missing = [i for i in order if int(i) not in pos]
        if missing or len(pos) != len(order):
            raise ArgumentError("the values and the weights are for different rooms; build both "
                                "from the same room layer")
        y = np.asarray(values.values, dtype=float)[[pos[int(i)] for i in order]]
    else:
        y = np.asarray(values, dtype=float).ravel()
        if len(y) != len(order):
            raise ArgumentError(f"values has {len(y)} entries but the weights have {len(order)} "
                                "rooms; give one value per room in w.id_order")
    if not np.isfinite(y).all():
        raise ArgumentError("values must be finite numbers (no NaN or infinity)")
    island = np.array([len(w.neighbors[i]) == 0 for i in order])
    keep = [i for i, isl in zip(order, island) if not isl]
    if len(keep) < 3:
        raise ArgumentError(f"only {len(keep)} room(s) have neighbours in these weights; the "
                            "statistics need at least 3 connected rooms (try other weights, e.g. "
                            "'walls' or 'knn:K')")
    with _quiet_libpysal():
        sub = W({i: list(w.neighbors[i]) for i in keep},
                {i: list(w.weights[i]) for i in keep}, id_order=keep, silence_warnings=True)
    return y, np.asarray(order), island, sub, y[~island]


def _positions(w):
    """Neighbour positions (in ``w.id_order``) and weights of each row of ``w``."""
    pos = {i: k for k, i in enumerate(w.id_order)}
    nbs = [np.array([pos[j] for j in w.neighbors[i]], dtype=np.int64) for i in w.id_order]
    wts = [np.asarray(w.weights[i], dtype=float) for i in w.id_order]
    return nbs, wts


#: Largest (rooms x permutations x neighbours) block held in memory at once.
_CHUNK = 4_000_000


def _conditional_p(y, nbs, wts, factor, permutations, seed):
    """Conditional randomisation of local statistics (the algorithm of esda's ``crand``).

    For room ``i`` the observed statistic is ``factor[i] * (w_i . y[neighbours])``; it is
    compared with the same sum over ``permutations`` random sets of ``k_i`` other rooms
    (room ``i`` itself is never drawn).  All rooms share one matrix of random draws, as
    in esda.  Returns the pseudo p-value of the tail the observed value lies in,
    ``(min(upper, lower) + 1) / (P + 1)`` with ``upper`` = random values >= observed and
    ``lower`` = random values <= observed, and the mean and standard deviation of the
    random values.

    Notes
    -----
    Two deliberate differences from esda's ``crand``:

    * Ties count in both tails.  esda counts ``random >= observed`` and folds with
      ``P - larger``, so a room at the minimum (no events, like all its neighbours)
      gets the smallest possible p-value, i.e. a "significant" cold spot, whenever
      values repeat (counts!).  Without ties both rules give the same p-value.
    * numpy (a seeded ``numpy.random.Generator``) instead of esda's numba kernels,
      which are compiled anew in every process (15-40 s).  The same seed gives the same
      p-values on every stack.
    """
    n = len(y)
    card = np.array([len(nb) for nb in nbs])
    kmax = int(card.max())
    rng = np.random.default_rng(seed)
    draws = np.empty((permutations, kmax), dtype=np.int64)
    for r in range(permutations):
        draws[r] = rng.choice(n - 1, size=kmax, replace=False)
    observed = np.array([factor[i] * float(wts[i] @ y[nbs[i]]) if len(nbs[i]) else 0.0
                         for i in range(n)])
    extreme = np.full(n, float(permutations))
    mean = np.zeros(n)
    std = np.zeros(n)
    for k in np.unique(card):
        if k == 0:
            continue
        members = np.nonzero(card == k)[0]
        idx = draws[:, :k]
        y0, y1 = y[idx], y[np.minimum(idx + 1, n - 1)]   # draw j >= i means room j + 1
        step = max(1, _CHUNK // max(1, permutations * k))
        for c in range(0, len(members), step):
            g = members[c:c + step]
            vals = np.where(idx[None] >= g[:, None, None], y1[None], y0[None])  # (g, P, k)
            wg = np.stack([wts[i] for i in g])
            rnd = np.einsum("gpk,gk->gp", vals, wg) * factor[g][:, None]
            obs = observed[g][:, None]
            tol = 1e-9 * np.maximum(1.0, np.abs(obs))  # same set, other summation order
            upper = (rnd >= obs - tol).sum(axis=1)
            lower = (rnd <= obs + tol).sum(axis=1)
            extreme[g] = np.minimum(upper, lower)
            mean[g] = rnd.mean(axis=1)
            std[g] = rnd.std(axis=1)
    return (extreme + 1.0) / (permutations + 1.0), mean, std


def _copy_w(w):
    with _quiet_libpysal():
        return W({i: list(w.neighbors[i]) for i in w.id_order},
                 {i: list(w.weights[i]) for i in w.id_order}, id_order=list(w.id_order),
                 silence_warnings=True)


def _binary(w):
    with _quiet_libpysal():
        b = W({i: list(w.neighbors[i]) for i in w.id_order},
              {i: [1.0] * len(w.neighbors[i]) for i in w.id_order}, id_order=list(w.id_order),
              silence_warnings=True)
    return b


def _fill(island, sub_values, fill, dtype=float):
    out = np.full(len(island), fill, dtype=dtype)
    out[~island] = sub_values
    return _readonly(out)
