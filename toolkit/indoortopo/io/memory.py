"""Memory estimate before a large read or allocation: :func:`memory_check` and the probe of available memory.

``INDOORTOPO_MEMORY_LIMIT`` (bytes) overrides the probe.
"""

import math
import os
from pathlib import Path

from ..errors import ArgumentError, MemoryLimitError


#: Environment variable that overrides the available memory (bytes).
MEMORY_LIMIT_ENV = "INDOORTOPO_MEMORY_LIMIT"

def format_bytes(n):
    for unit, size in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{int(n)} bytes"


def available_memory():
    """Bytes of memory available to this process, or None if unknown."""
    override = os.environ.get(MEMORY_LIMIT_ENV)
    if override is not None and override.strip():
        try:
            value = int(float(override))
        except ValueError:
            raise ArgumentError(
                f"environment variable {MEMORY_LIMIT_ENV}={override!r} is not a number of bytes; "
                "set it to an integer or unset it"
            ) from None
        if value < 0:
            raise ArgumentError(f"environment variable {MEMORY_LIMIT_ENV}={override!r} is negative")
        return value
    available = None
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    available = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        available = None
    if available is None:
        try:
            available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            available = None
    # A cgroup (container) limit can be tighter than the machine's memory.
    try:
        limit = _cgroup_limit()
        if limit is not None:
            used = int(Path("/sys/fs/cgroup/memory.current").read_text().strip())
            room = max(limit - used, 0)
            available = room if available is None else min(available, room)
    except (OSError, ValueError):
        pass
    return available


def _cgroup_limit():
    """The cgroup v2 memory limit in bytes, None for none (raises OSError/ValueError when unreadable)."""
    limit = Path("/sys/fs/cgroup/memory.max").read_text().strip()
    return None if limit == "max" else int(limit)


def total_memory():
    """Bytes of memory of this machine (psutil, else ``os.sysconf``), capped by a cgroup v2 limit."""
    try:
        import psutil
        total = psutil.virtual_memory().total
    except ImportError:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    try:
        limit = _cgroup_limit()
        if limit is not None:
            total = min(total, limit)
    except (OSError, ValueError):
        pass
    return int(total)


def memory_check(shape, bytes_per_pixel, *, what):
    """Raise :class:`MemoryLimitError` if a job would not fit in memory.

    Parameters
    ----------
    shape : tuple of int
        Raster shape, e.g. (rows, cols).
    bytes_per_pixel : float
        Estimated working memory per pixel.
    what : str
        What needs the memory, for the message (e.g. ``"reading plan.tif"``).

    Notes
    -----
    Available memory is ``MemAvailable`` from ``/proc/meminfo`` (fallback:
    ``os.sysconf``), capped by a cgroup v2 limit if there is one.  The
    environment variable ``INDOORTOPO_MEMORY_LIMIT`` (bytes) overrides it.
    If the amount cannot be found the check passes.

    Examples
    --------
    >>> memory_check((100, 100), 40, what="a tiny plan")
    """
    try:
        dims = [int(s) for s in shape]
        bpp = float(bytes_per_pixel)
    except (TypeError, ValueError):
        raise ArgumentError(
            f"memory_check needs a shape of ints and a number of bytes, got {shape!r}, {bytes_per_pixel!r}"
        ) from None
    if any(d < 0 for d in dims) or not bpp >= 0:
        raise ArgumentError(f"memory_check: negative shape {shape!r} or bytes_per_pixel {bytes_per_pixel!r}")
    need = math.prod(dims) * bpp
    available = available_memory()
    if available is None or need <= available:
        return
    raise MemoryLimitError(
        f"{what} needs about {format_bytes(need)} ({' x '.join(map(str, dims))} pixels), "
        f"this machine has {format_bytes(available)} available; crop or downsample the "
        "floorplan (or free memory) and try again"
    )
