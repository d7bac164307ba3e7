"""Argument checks shared by the public entry points."""

import math

import numpy as np

from .errors import ArgumentError, CancelledError, FloorplanError

__all__ = []


def free_mask(free, name="free"):
    """Return ``free`` as a C-contiguous 2-D bool array, or raise a clear error."""
    arr = np.asarray(free)
    if arr.ndim != 2:
        raise FloorplanError(
            f"{name} must be a 2-D (rows, cols) mask, got an array of shape {arr.shape}; "
            "read a single band or pass band=..."
        )
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise FloorplanError(f"{name} is empty (shape {arr.shape})")
    if arr.dtype != bool:
        if not (np.issubdtype(arr.dtype, np.integer) and arr.min() >= 0 and arr.max() <= 1):
            raise FloorplanError(
                f"{name} must be boolean (True = walkable) or 0/1 integers, got dtype {arr.dtype}; "
                "binarise it first, e.g. with indoortopo.io.floorplan_from_array(..., free_threshold=...)"
            )
        arr = arr.astype(bool)
    if not arr.any():
        raise FloorplanError(f"{name} has no free (walkable) pixel; check the threshold or invert the plan")
    return np.ascontiguousarray(arr)


def level(tau, name="tau"):
    """Check a threshold level ``tau`` (an integer >= 0)."""
    if isinstance(tau, (bool, np.bool_)) or not isinstance(tau, (int, np.integer)):
        raise ArgumentError(f"{name} must be an integer layer index >= 0, got {tau!r}")
    if tau < 0:
        raise ArgumentError(f"{name} must be >= 0, got {tau}; layer 0 is the whole free space")
    return int(tau)


def coord(value):
    """A map coordinate for a message, with every digit the user typed (no ``5.318e+06``).

    >>> coord(5318000.0), coord(413000.25), coord(0.1 + 0.2)
    ('5318000', '413000.25', '0.3')
    """
    return f"{float(value):.15g}"


def choice(value, options, name):
    if value not in options:
        raise ArgumentError(f"{name} must be one of {', '.join(map(repr, options))}; got {value!r}")
    return value


def number(value, name, *, low=0.0, high=math.inf, allow_none=True):
    """``value`` as a float in ``[low, high]`` (None passes when ``allow_none``), else ArgumentError."""
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value) or not low <= value <= high:
        raise ArgumentError(f"{name} must be a number in [{low:g}, {high:g}], got {value!r}")
    return float(value)


def count(value, name, low=1):
    """``value`` as an int of at least ``low`` (no bool), else ArgumentError."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < low:
        raise ArgumentError(f"{name} must be an integer >= {low}, got {value!r}")
    return int(value)


class Progress:
    """Report stages of a long job to an optional ``callback(fraction, message)``.

    The callback may return ``False`` to cancel the job, which then raises
    :class:`~indoortopo.errors.CancelledError` at the next stage boundary.
    """

    def __init__(self, callback, start=0.0, stop=1.0):
        self.callback = callback
        self.start = start
        self.stop = stop

    def __call__(self, fraction, message):
        if self.callback is None:
            return
        f = self.start + (self.stop - self.start) * min(max(fraction, 0.0), 1.0)
        if self.callback(f, message) is False:
            raise CancelledError(f"cancelled during: {message}")

    def sub(self, start, stop):
        """A progress reporter for the part [start, stop] of this one."""
        span = self.stop - self.start
        return Progress(self.callback, self.start + span * start, self.start + span * stop)
