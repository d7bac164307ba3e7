"""Memory of a plan and of a worker: :func:`estimate_memory` from the raster header, sizes."""

import os

from .. import io
from ..errors import ArgumentError
from .plans import _is_url, PlanSpec


#: Resident memory of a worker process with indoortopo's libraries imported and
#: its kernels compiled (bytes), used when the workers cannot measure it: 400 MiB
#: measured on the PyPI stack, 590 MiB on Debian 12's.
WORKER_BASELINE = 600 * 2**20


def estimate_memory(plan):
    """Estimated working memory of the rooms job on a plan, in bytes (None if unknown).

    ``jobs.BYTES_PER_PIXEL`` times the pixels of the raster, read from its
    header (rasterio opens it without reading the pixels; ROS YAML: the
    image it names; Moving AI: the ``height``/``width`` lines).  None for a
    URL or a file whose header cannot be read (its task then reports why).

    Parameters
    ----------
    plan : PlanSpec or str or os.PathLike

    Examples
    --------
    >>> estimate_memory("no-such-plan.tif") is None
    True
    """
    from ..topology.jobs import BYTES_PER_PIXEL  # lazy: jobs loads the rooms stage's numba kernels
    path = plan.path if isinstance(plan, PlanSpec) else os.fspath(plan)
    if _is_url(path):
        return None
    try:
        rows, cols = io.plan_shape(path)
    except Exception:
        return None
    return int(rows) * int(cols) * BYTES_PER_PIXEL


def _parse_bytes(value, name="memory_limit"):
    if value is None:
        return None
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if value <= 0:
            raise ArgumentError(f"{name} must be positive, got {value!r}")
        return int(value)
    from dask.utils import parse_bytes
    try:
        n = parse_bytes(str(value))
    except (ValueError, KeyError, TypeError):
        raise ArgumentError(f"{name} must be a size such as '4GB' or '512MiB', got {value!r}") from None
    if n <= 0:
        raise ArgumentError(f"{name} must be positive, got {value!r}")
    return int(n)
