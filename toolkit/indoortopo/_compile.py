"""The compiled kernels: which there are, whether they are compiled, and compiling them ahead.

numba compiles a kernel the first time it is called and keeps the machine
code in its on-disk cache (``NUMBA_CACHE_DIR``, or ``__pycache__`` next to
the source), so only the first run on a machine waits for it.  This module
lists every kernel that Python code calls (:data:`KERNELS`, with the one
signature each is called with), so that

* a job can tell, from the cache's index files alone and without compiling
  anything, that its kernels are not compiled yet (:func:`cold`), and say so
  before the wait (:func:`prepare`, called by the jobs);
* ``indoortopo compile`` (:func:`compile_kernels`) compiles all of them ahead,
  in parallel processes (worker processes, and this one for a share of its
  own), each kernel on its own, so the first real run finds the cache warm.

numba compiles a jitted function once per argument types, and a literal
argument (``f(x, True)``, ``f(x, 1)``, a counter that starts as ``0``) is a
type of its own: each literal value compiles a specialisation, and a counter
is first typed as its literal during type inference, which compiles one
nobody calls.  Kernels pass such arguments as variables (``np.bool_(True)``,
``np.int64(0)``).

A kernel's signature here must be the types it is called with: a call with
other types compiles a specialisation of its own on first use (nothing
breaks, it is just not prepared ahead).  ``tests/toolkit/test_compile.py``
checks that the jobs call every kernel with the listed types.  When you add
a kernel called from Python, or change the arguments of one, update
:data:`KERNELS` (and :data:`COST`).
"""

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

from .errors import CancelledError

__all__ = ["KERNELS", "GROUPS", "RARE", "COST", "kernel_names", "cold", "estimate", "compile_kernels",
           "prepare", "cache_dir", "MESSAGE"]

#: Module -> {kernel: argument types (numba's signature syntax)}; C-contiguous is ``::1``.
KERNELS = {
    "topology._kernels": {
        "_chessboard_height": "(uint8[:, ::1], int64, int32[:, ::1])",
        "degree": "(uint8[:, ::1],)",
        "_ascent": "(int32[:, ::1], uint8[::1], int32[::1], int64[::1], int64, int64)",
        "_flat_pixels": "(int32[::1], int64, int64[::1], int64[::1], int64[::1], int64, int64)",
        "_label_kernels": "(int32[:, ::1], uint8[::1], int32[::1], int64[::1])",
        "_follow_chains": "(uint8[::1], int32[::1], int64, int64, int64, int64)",
        "_basin_tables": "(int32[:, ::1], int32[:, ::1], int64[::1], int64[:, :, ::1], int64[:, :, ::1],"
                         " int64[::1], int64[::1], int64, int64)",
        "basin_boundaries": "(int32[:, ::1], int32[:, ::1], int64[::1])",
        "_gather_pairs": "(int64[:, :, ::1], int64[::1], int32[::1], int32[::1], int32[::1], int64[::1],"
                         " int64[::1])",
        "_merge_tables": "(int64[:, :, ::1],)",
        "group_pixels": "(int64[::1], int64[::1], int64)",
        "kruskal": "(int64, int64[::1], int64[::1], int64[::1], int64[::1])",
        "expand_tree": "(int64[::1], int64[::1], int64, int64[::1])",
        "accumulate_tree": "(int32[::1], int64[::1], int64[::1], int64[:, ::1], int64[::1], int32[::1],"
                           " int64[:, ::1])",
        "reduce_bbox": "(int64[::1], int64[:, ::1], int64)",
        "_relabel": "(int32[:, :], int32[::1], int32[:, ::1])",
    },
    "topology._runs": {
        "_count_runs": "(uint8[::1], uint64[::1], int64, int64, boolean, int64[::1])",
        "_fill_runs": "(uint8[::1], uint64[::1], int64, int64, boolean, int64[::1], int64[::1], int64[::1])",
        "_components": "(int64[::1], int64[::1], int64[::1], int64, int64)",
        "_small_roots": "(int64[::1], boolean[::1], int64, boolean, boolean[::1])",
        "_paint": "(int64[::1], int64[::1], int64[::1], int64[::1], boolean[::1], boolean[:, ::1])",
        "_large_at": "(int64[::1], int64[::1], int64[::1], int64[::1], boolean[::1], int64[::1], int64[::1])",
        "_touching": "(int64[::1], int64[::1], int64[::1], int64[::1], int64, int64, int64[::1], int64[::1])",
    },
    "topology._openings": {
        "_transpose_words": "(uint8[::1], uint64[::1], int64, int64, uint8[::1], uint64[::1], int64)",
        "_find_chords": "(uint8[::1], uint64[::1], int64, int64, int64, int64, int64, int64, float64, float64,"
                        " float64, int64[:, :, ::1], int64[::1], int64, int64)",
        "_shortest": "(int64[:, ::1], int64)",
        "fill_from_neighbours": "(int32[:, ::1], boolean[:, ::1], int64[::1], int64[::1])",
    },
    "topology._furniture": {
        "_candidates": "(boolean[:, ::1], int64, boolean[:, ::1], int64[::1], int64[::1], int64, int64, int64)",
        "_pieces": "(int32[:, ::1], boolean[:, ::1], int64[::1], int64[::1], int64, int32[::1], int32[::1],"
                   " int32[::1], int64[::1])",
        "_paint": "(int32[:, ::1], int32[::1], int32[::1], int32[::1], int64)",
    },
    "topology._trace": {
        "trace_rings": "(int32[:, ::1], int64, boolean)",
    },
    "routing._kernels": {
        "bucket_dijkstra": "(int32[::1], float64[:, ::1], int64, int64, int64, float64, int64, boolean,"
                           " float64[::1], uint8[::1], int32[::1], int32[::1], int32[::1])",
        "reset": "(float64[::1], int32[::1], int64, int64)",
        "trace": "(uint8[::1], int64, int64, int64)",
    },
    "routing._alternatives_kernels": {
        "search": "(int32[::1], float64[:, ::1], int64, int64, int64, float64, float64, float64, int64,"
                  " boolean, float64[::1], int32[::1], float64[::1], uint8[::1], float64[::1], float64,"
                  " int64, float64[::1], float64[::1], uint8[::1], int32[::1], int32[::1], int32[::1])",
        "path_cost": "(int32[::1], float64[:, ::1], int64, int64[::1])",
        "plateaus": "(float64[::1], uint8[::1], float64[::1], uint8[::1], int64, int64, int64, float64,"
                    " int64, int64)",
        "ellipse": "(float64[::1], float64[::1], int64, int64, float64, float64, uint8[::1])",
        "penalised_cost": "(int32[::1], float64[:, ::1], int64, int64[::1], float64[::1], int32[::1],"
                          " float64[::1])",
        "band_pixels": "(int32[::1], int64, int64[::1], int64, int64, int32[::1], int64)",
    },
    "topology._doorways": {
        "door_lines": "(uint8[:, ::1], int32[:, ::1], float64[::1], float64[::1], int64[::1], int64[:, ::1],"
                      " int64, float64[:, :, ::1], int64, int64)",
        "_straighten": "(int32[:, ::1], boolean[:, ::1], int32[:, ::1], float64[:, :, ::1], int32[::1],"
                       " int32[::1], int32[::1], int64[::1], boolean[::1])",
        "_border": "(int32[:, ::1], float64[:, :, ::1], int32[::1], int32[::1], int64[::1], int64[::1],"
                   " int64[::1])",
        "_borders": "(int32[:, ::1], int64[:, ::1], int64[::1], int64[::1])",
    },
    "topology._scans": {
        "_angle_sums": "(uint8[:, ::1],)",
        "_row_counts": "(int32[:, ::1],)",
        "_room_stats": "(int32[:, ::1], int32[:, :], int64, int64)",
        "_dotted_rows": "(boolean[:, ::1], boolean[:, ::1], boolean[:, ::1], int64, int64, float64)",
        "_dotted_cols": "(boolean[:, ::1], boolean[:, ::1], boolean[:, ::1], int64, int64, float64)",
        "_outline": "(int32[:, ::1], int64, int32[:, ::1], int64, int64, int64)",
        "_fragments": "(int32[:, ::1], int64, int64, boolean[:, ::1], boolean[:, ::1])",
    },
}

_ROOMS = ("topology._kernels", "topology._runs", "topology._openings", "topology._furniture", "topology._doorways",
          "topology._trace")
#: The kernels each job needs (a job prepares only these): a module stands for
#: its kernels except the :data:`RARE` ones, ``module.kernel`` for one kernel.
#: A plan with unknown space is segmented as a scan (``_scans``, group "scan").
GROUPS = {
    "rooms": _ROOMS,
    "scan": _ROOMS + ("topology._scans", "topology._kernels.basin_boundaries"),
    "tree": ("topology._kernels", "topology._trace"),
    "pyramid": ("topology._kernels", "topology._trace"),
    "route": _ROOMS + ("topology._scans", "topology._kernels.basin_boundaries", "routing._kernels"),
    "alternatives": _ROOMS + ("topology._scans", "topology._kernels.basin_boundaries", "routing._kernels",
                              "routing._alternatives_kernels"),
}
#: Kernels the jobs call only for an option or a rare case (the degree raster,
#: the pairs of a band too full for its buffer, the paper method's relabelling):
#: a job does not prepare them (each compiles on its first use, in a second or
#: two), ``indoortopo compile`` does.
RARE = ("topology._kernels.degree", "topology._kernels.basin_boundaries", "topology._kernels._relabel")

#: Compile time of each kernel in seconds, measured on the project's 2-core
#: machine (CPU seconds, one kernel after the other in one process, scaled to
#: a quiet machine;
#: ``indoortopo compile`` prints them); for the estimate a job prints and for
#: sharing the work between processes.  Kernels not listed count 1 s.
COST = {
    "topology._kernels._chessboard_height": 2.6, "topology._kernels.degree": 1.1, "topology._kernels._ascent": 1.4,
    "topology._kernels._flat_pixels": 0.2, "topology._kernels._label_kernels": 1.8,
    "topology._kernels._follow_chains": 0.5,
    "topology._kernels._basin_tables": 3.2, "topology._kernels.basin_boundaries": 1.5,
    "topology._kernels._gather_pairs": 0.2,
    "topology._kernels._merge_tables": 0.2, "topology._kernels.group_pixels": 0.7, "topology._kernels.kruskal": 0.4,
    "topology._kernels.expand_tree": 0.6, "topology._kernels.accumulate_tree": 0.9,
    "topology._kernels.reduce_bbox": 0.5,
    "topology._kernels._relabel": 0.4, "topology._runs._count_runs": 0.5, "topology._runs._fill_runs": 0.4,
    "topology._runs._components": 0.7,
    "topology._runs._small_roots": 0.2, "topology._runs._paint": 0.5, "topology._runs._large_at": 0.3,
    "topology._runs._touching": 0.2,
    "topology._openings._transpose_words": 1.6, "topology._openings._find_chords": 1.4,
    "topology._openings._shortest": 0.4,
    "topology._openings.fill_from_neighbours": 0.3, "topology._furniture._candidates": 1.5,
    "topology._furniture._pieces": 0.6,
    "topology._furniture._paint": 0.1, "topology._trace.trace_rings": 2.7, "routing._kernels.bucket_dijkstra": 0.5,
    "routing._kernels.reset": 0.3, "routing._kernels.trace": 0.1, "routing._alternatives_kernels.search": 0.7,
    "routing._alternatives_kernels.path_cost": 0.3, "routing._alternatives_kernels.plateaus": 0.5,
    "routing._alternatives_kernels.ellipse": 0.1, "routing._alternatives_kernels.penalised_cost": 0.4,
    "routing._alternatives_kernels.band_pixels": 0.7, "topology._doorways.door_lines": 2.7,
    "topology._doorways._straighten": 2.4,
    "topology._doorways._border": 0.4, "topology._doorways._borders": 0.2, "topology._scans._angle_sums": 1.7,
    "topology._scans._row_counts": 0.8,
    "topology._scans._room_stats": 2.7, "topology._scans._outline": 1.0, "topology._scans._fragments": 0.6,
}

#: What a job says before it compiles.
MESSAGE = "preparing the fast kernels for this machine, once: about {seconds:.0f} s"

_lock = threading.RLock()  # one compile at a time per process; jobs wait for a background one
_ready = set()  # groups found compiled in this process (their kernels stay loaded or cached)


def kernel_names(groups=None):
    """``module.kernel`` names of the kernels of ``groups`` (all when None), in registry order."""
    if groups is None:
        return [f"{m}.{k}" for m in KERNELS for k in KERNELS[m]]
    chosen = set()
    for g in groups:
        for entry in GROUPS[g]:
            module, kernel = (entry, "") if entry in KERNELS else entry.rsplit(".", 1)
            chosen.update([entry] if kernel else [f"{module}.{k}" for k in KERNELS[module]
                                                 if f"{module}.{k}" not in RARE])
    return [n for n in kernel_names() if n in chosen]


def _dispatcher(name):
    import importlib
    module, kernel = name.rsplit(".", 1)
    return getattr(importlib.import_module(f"{__package__}.{module}"), kernel)


def _argtypes(name):
    from numba.core import sigutils
    module, kernel = name.rsplit(".", 1)
    return tuple(sigutils.normalize_signature(KERNELS[module][kernel])[0])


def cache_dir():
    """The folder numba keeps the compiled kernels in (for messages)."""
    return Path(_dispatcher("topology._kernels._ascent")._cache.cache_path)


def _is_warm(name):
    disp = _dispatcher(name)
    sig = _argtypes(name)
    if sig in disp.overloads:
        return True
    try:
        index = disp._cache._cache_file._load_index()
    except Exception:  # an unreadable index is a cold one: numba overwrites it
        return False
    return any(key[0] == sig for key in index)


def cold(names=None):
    """The kernels (of ``names``, default all) that are neither in this process nor in numba's cache.

    Reads only the cache's small index files, which numba keeps per source
    file stamp and numba version, so an edited module or another numba
    counts as cold.
    """
    return [n for n in (kernel_names() if names is None else names) if not _is_warm(n)]


def _cost(name):
    return COST.get(name, 1.0)


_START = 2.0  # seconds for a worker process to start and import numba


def _processes(processes, names):
    if processes is None:
        processes = os.cpu_count() or 1
    return max(1, min(int(processes), len(names)))


def _plan(names, processes, here=False):
    """Share ``names`` out among ``processes`` lists, longest first (LPT); and the seconds of the longest.

    Each list but the first is a worker's, which starts :data:`_START`
    seconds late; with ``here`` the first is compiled in this process,
    which has started already.
    """
    parts = [[] for _ in range(processes)]
    load = [0.0 if here and i == 0 else _START for i in range(processes)]
    for n in sorted(names, key=_cost, reverse=True):
        i = load.index(min(load))
        parts[i].append(n)
        load[i] += _cost(n)
    return parts, max(load)


def estimate(names, processes=None, *, here=False):
    """Seconds that compiling ``names`` takes, about, with ``processes`` (``here``: see :func:`compile_kernels`)."""
    if not names:
        return 0.0
    p = _processes(processes, names)
    if p == 1:
        return sum(map(_cost, names))
    return _plan(names, p, here)[1]


def _python(python):
    """The interpreter for worker processes: ``python``, or this one when it is Python (not e.g. QGIS)."""
    if python:
        return python
    exe = sys.executable or ""
    return exe if os.path.basename(exe).lower().startswith("python") else None


def _compile_here(name):
    """Compile ``name`` in this process; returns (wall, CPU) seconds."""
    t, c = time.perf_counter(), time.process_time()
    _dispatcher(name).compile(_argtypes(name))
    return time.perf_counter() - t, time.process_time() - c


def _attempt(name):
    """Compile ``name`` in this process: ``(status, name, detail)`` as a worker reports it."""
    try:
        wall, cpu = _compile_here(name)
    except Exception as exc:  # reported; the kernel then compiles on first use
        return "fail", name, " ".join(f"{type(exc).__name__}: {exc}".split())
    return "ok", name, f"{wall:.3f} {cpu:.3f}"


def _worker(names):
    """Entry point of a worker process: compile ``names``, one status line each on stdout."""
    for name in names:
        print(" ".join(_attempt(name)), flush=True)


def _env():
    import numba
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parent.parent)  # the folder holding this package
    env["PYTHONPATH"] = os.pathsep.join([root] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    if numba.config.CACHE_DIR:  # set in this process; the workers must write the same cache
        env["NUMBA_CACHE_DIR"] = numba.config.CACHE_DIR
    return env


def _in_workers(parts, python, report, cancelled, here=()):
    """Run one worker process per part, and compile ``here`` in this process meanwhile.

    ``report(status, name, detail)`` per kernel, always from this thread;
    returns True if the workers ran.
    """
    code = "import sys; from indoortopo._compile import _worker; _worker(sys.argv[1:])"
    try:
        procs = [subprocess.Popen([python, "-c", code, *part], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                  stdin=subprocess.DEVNULL, env=_env(), text=True) for part in parts]
    except OSError:
        return False
    lines = []
    cond = threading.Condition()

    def read(p):
        for line in p.stdout:
            with cond:
                lines.append(line.rstrip("\n"))
                cond.notify()
        with cond:
            lines.append(None)
            cond.notify()

    readers = [threading.Thread(target=read, args=(p,), daemon=True) for p in procs]
    for r in readers:
        r.start()
    ended = [0]

    def take(wait):
        """Report the workers' lines read so far; with ``wait``, until every worker has ended."""
        while ended[0] < len(procs):
            with cond:
                while not lines:
                    if not wait:
                        return
                    cond.wait(0.25)
                    if not lines and cancelled is not None and cancelled():
                        raise CancelledError("compiling the kernels was cancelled")
                line = lines.pop(0)
            if line is None:
                ended[0] += 1
                continue
            status, name, detail = (line.split(" ", 2) + ["", ""])[:3]
            if status in ("ok", "fail"):
                report(status, name, detail)

    try:
        for name in here:
            if cancelled is not None and cancelled():
                raise CancelledError("compiling the kernels was cancelled")
            report(*_attempt(name))
            take(False)
        take(True)
    except BaseException:
        for p in procs:
            p.kill()
        raise
    finally:
        for p in procs:
            p.wait()
            p.stdout.close()
    return True


def compile_kernels(names=None, *, processes=None, progress=None, python=None, cancelled=None, here=False):
    """Compile the kernels ``names`` (default: all cold ones) into numba's cache, ahead of use.

    Parameters
    ----------
    names : list of str, optional
        ``module.kernel`` names (see :data:`KERNELS`); default every kernel
        not compiled yet.
    processes : int, optional
        Worker processes compiling at once (default: the CPU count).  Each
        compiles a share of the kernels, the most expensive first; with one,
        or without a Python interpreter to start (e.g. inside QGIS, unless
        ``python`` is given), they are compiled in this process.
    progress : callable, optional
        ``progress(fraction, message)`` after each kernel; return ``False``
        to cancel (raises :class:`~indoortopo.errors.CancelledError`).
    python : str, optional
        The Python interpreter for the workers (default this one).
    cancelled : callable, optional
        Polled while the workers compile; when it returns True they are
        stopped and :class:`~indoortopo.errors.CancelledError` is raised.
    here : bool, default False
        Compile one share in this process too, while ``processes - 1``
        workers compile the rest: one process fewer to start, and the
        kernels of that share are loaded here already (for a process that
        runs them next; not for one that must stay responsive, such as
        QGIS's).

    Returns
    -------
    dict
        ``{name: seconds}`` for each kernel compiled, and ``{name: error}``
        (a str) for each that failed, which then compiles on first use and
        raises its error there.

    Examples
    --------
    >>> compile_kernels([]) == {}
    True
    """
    with _lock:
        names = cold() if names is None else list(names)
        unknown = [n for n in names if n not in kernel_names()]
        if unknown:
            raise ValueError(f"unknown kernels {unknown}; the kernels are: {', '.join(kernel_names())}")
        done = {}

        def report(status, name, detail):
            done[name] = float(detail.split()[0]) if status == "ok" else detail  # detail: "wall cpu"
            if progress is not None:
                msg = (f"compiled {name} ({done[name]:.1f} s)" if status == "ok"
                       else f"could not compile {name} ahead ({detail}); it compiles on first use")
                if progress(len(done) / len(names), f"[{len(done)}/{len(names)}] {msg}") is False:
                    raise CancelledError("compiling the kernels was cancelled")

        if not names:
            return done
        p = _processes(processes, names)
        exe = _python(python)
        if p > 1 and exe and estimate(names, p, here=here) < sum(map(_cost, names)):
            parts, _ = _plan(names, p, here)
            mine, parts = (parts[0], parts[1:]) if here else ([], parts)
            if _in_workers([q for q in parts if q], exe, report, cancelled, mine) and all(n in done for n in names):
                return done
        for name in names:
            if name in done:
                continue
            if cancelled is not None and cancelled():
                raise CancelledError("compiling the kernels was cancelled")
            report(*_attempt(name))
        return done


def prepare(group, progress, *, processes=None):
    """Before a job: compile its cold kernels, saying so first; does nothing when all are warm.

    ``group`` is a key of :data:`GROUPS`; ``progress`` a
    :class:`~indoortopo._validate.Progress` (or any ``progress(fraction,
    message)`` callable).  Waits for a compile already running in this
    process (the QGIS plugin's background task) instead of starting another.
    """
    if group in _ready:
        return
    names = kernel_names([group])
    if not cold(names):
        _ready.add(group)
        return
    if not _lock.acquire(blocking=False):
        progress(0.0, "waiting for the fast kernels being prepared in the background (once per machine)")
        _lock.acquire()
    try:
        _prepare(names, progress, processes)
    finally:
        _lock.release()


def _prepare(names, progress, processes):
    todo = cold(names)  # a background compile may have done them meanwhile
    if not todo:
        return
    p = _processes(processes, todo) if _python(None) else 1
    progress(0.0, MESSAGE.format(seconds=estimate(todo, p, here=True)))
    last = [time.perf_counter(), 0.0]

    def every_few_seconds(fraction, message):  # a line now and then, not one per kernel
        now = time.perf_counter()
        if fraction >= 1 or (now - last[0] >= _EVERY and fraction - last[1] >= 0.1):
            last[:] = now, fraction
            progress(0.0, f"preparing the kernels: {100 * fraction:.0f}% done")

    compile_kernels(todo, processes=p, progress=every_few_seconds, here=True)  # the job runs them next


_EVERY = 5.0  # seconds between the progress lines of prepare (and at least 10 % more done)
