"""Running a compiled kernel over bands of an index range in threads of their own.

A numba ``prange`` loop costs a second or more of compiling per kernel on
a machine's first run (its body becomes a gufunc with a pipeline of its
own); a ``nogil`` kernel that does the indices ``lo:hi`` of the loop,
called from a few Python threads, runs the same bands in parallel at
nearly no compile cost.  The bands are contiguous and about equal, as
numba's static schedule makes them, and their number is numba's thread
count (:func:`numba.get_num_threads`, which ``indoortopo batch`` sets per
worker), so the results do not depend on it.
"""

import threading

import numba

__all__ = ["run", "ahead"]


def run(kernel, n, *args):
    """``[kernel(*args, lo, hi) for each band lo:hi of range(n)]``, the bands in parallel threads.

    Examples
    --------
    >>> sum(run(lambda lo, hi: list(range(lo, hi)), 5), [])
    [0, 1, 2, 3, 4]
    """
    k = max(1, min(int(n), numba.get_num_threads()))
    cuts = [i * n // k for i in range(k + 1)]
    out = [None] * k
    errors = []

    def band(i):
        try:
            out[i] = kernel(*args, cuts[i], cuts[i + 1])
        except BaseException as exc:  # raised in the calling thread below
            errors.append(exc)

    threads = [threading.Thread(target=band, args=(i,)) for i in range(1, k)]
    for t in threads:
        t.start()
    band(0)
    for t in threads:
        t.join()
    if errors:
        raise errors[0]
    return out


def ahead(fn, *args):
    """Start ``fn(*args)`` in a thread of its own; returns a function that waits for it and gives its result.

    For work that does not depend on what the calling thread does next
    (compiled ``nogil`` kernels): it runs on a core the caller leaves idle.
    An exception is raised by the function returned.

    Examples
    --------
    >>> ahead(sum, [1, 2, 3])()
    6
    """
    box = []

    def work():
        try:
            box.append((True, fn(*args)))
        except BaseException as exc:  # raised in the waiting thread
            box.append((False, exc))

    thread = threading.Thread(target=work)
    thread.start()

    def result():
        thread.join()
        ok, value = box[0]
        if not ok:
            raise value
        return value

    return result
