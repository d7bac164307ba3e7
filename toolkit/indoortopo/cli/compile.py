"""``indoortopo compile``: compile the numba kernels into the on-disk cache ahead of use."""

import os

from ..errors import ArgumentError
from . import options

__all__ = []


def add_arguments(p):
    options.describe(
        p, "Compile every numba kernel of indoortopo into numba's on-disk cache, so that "
           "the first real command does not wait for it.  Commands compile what they need "
           "on first use anyway (and say so); this does it ahead, in parallel worker "
           "processes.  Kernels compiled already are skipped.",
        "The cache is numba's: NUMBA_CACHE_DIR if set, otherwise __pycache__ next to the "
        "installed sources.  It stays valid until indoortopo or numba is updated.")
    p.add_argument("--processes", "-j", type=int, metavar="N",
                   help="worker processes compiling at once (default: the number of CPUs)")
    p.set_defaults(run=run)


def run(args, progress):
    from .. import _compile  # lazy: start-up: the command's work, not its parser
    if args.processes is not None and args.processes < 1:
        raise ArgumentError(f"--processes must be at least 1, got {args.processes}")
    todo = _compile.cold()
    total = len(_compile.kernel_names())
    if not todo:
        progress(1.0, f"all {total} kernels are compiled already (cache: {_compile.cache_dir()})")
        return
    p = args.processes or os.cpu_count() or 1
    progress(0.0, f"compiling {len(todo)} of {total} kernels in {min(p, len(todo))} processes: "
                  f"about {_compile.estimate(todo, p, here=True):.0f} s")
    done = _compile.compile_kernels(todo, processes=p, progress=progress, here=True)
    failed = {k: v for k, v in done.items() if isinstance(v, str)}
    progress(1.0, f"compiled {len(done) - len(failed)} kernels into {_compile.cache_dir()}"
                  + (f"; {len(failed)} could not be compiled ahead and compile on first use"
                     if failed else ""))
