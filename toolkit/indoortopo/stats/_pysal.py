"""libpysal and esda, imported once and quietly, and the warning filters their calls need (private to stats)."""

import contextlib
import warnings

import numpy as np

with warnings.catch_warnings():
    # libpysal 4.7 (Debian 12) polls a web page on import and warns when offline.
    warnings.filterwarnings("ignore", message="Remote data sets not available",
                            category=UserWarning)
    import libpysal
    from libpysal.weights import W
    import esda
    from esda.getisord import G_Local

__all__ = []

_FULLY_CONNECTED = "The weights matrix is not fully connected"


@contextlib.contextmanager
def _quiet_libpysal():
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=_FULLY_CONNECTED)
        warnings.filterwarnings("ignore", message=".*disconnected component.*")
        warnings.filterwarnings("ignore", message=".*island.*", category=UserWarning,
                                module="libpysal")
        warnings.filterwarnings("ignore", category=RuntimeWarning, module="esda")
        # esda >= 2.6 announces a change of its default p_sim to two-sided; we keep the
        # directed (folded) p_sim, the only one esda 2.5 has, and double it ourselves.
        warnings.filterwarnings("ignore", message="The alternative hypothesis for conditional",
                                category=DeprecationWarning)
        yield


@contextlib.contextmanager
def _seeded(seed):
    """Seed numpy's global generator for esda code without a ``seed`` option; restore after."""
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)
