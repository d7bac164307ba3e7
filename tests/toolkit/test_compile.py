"""The kernel registry, the cold-cache message, ``indoortopo compile`` and lazy imports.

The slow tests start from an empty numba cache (a fresh ``NUMBA_CACHE_DIR``)
in subprocesses, as a user's first run on a new machine does.
"""

import json
import os
import subprocess
import sys
import textwrap

import pytest

from indoortopo import _compile
from indoortopo.synthetic import sample_path

SAMPLE = str(sample_path())
MESSAGE_START = _compile.MESSAGE.split("{")[0]  # "preparing the fast kernels for this machine, once: about "


def _run(args, cache, **kw):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    return subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True, timeout=1800, **kw)


# every job of the toolkit on the sample, then what numba did per kernel
_CHECK = textwrap.dedent("""
    import json, sys
    from numba.core.registry import CPUDispatcher
    from indoortopo import _compile, io
    from indoortopo.topology import jobs
    from indoortopo.routing.alternatives import alternatives_job
    from indoortopo.routing import route_job
    plan = io.read_floorplan(sys.argv[1])
    r = jobs.rooms_job(plan)
    r.layers, r.tree
    jobs.rooms_job(plan, method="paper").layers
    jobs.rooms_job(plan, openings=False, furniture=False).pyramid.degree
    jobs.pyramid_job(plan, tau=5).component_layer
    a, b = (413001.5, 5317998.5), (413043.5, 5317971.5)
    route_job(plan, a, b)
    route_job(plan, a, b, weighting="plain", corner_cutting=True)
    for m in ("penalty", "penalty-topology", "plateau", "plateau-height"):
        alternatives_job(plan, a, b, k=3, method=m)
    # the same plan as a robot's scan: its left 40 columns unknown space
    import dataclasses
    import numpy as np
    unknown = np.zeros(plan.shape, bool)
    unknown[:, :40] = True
    scan = io.floorplan_from_array(plan.free & ~unknown, transform=plan.transform, crs=plan.crs)
    jobs.rooms_job(dataclasses.replace(scan, unknown=unknown)).layers
    out = {"misses": {}, "hits": [], "unregistered": [], "cold": _compile.cold()}
    registered = set(_compile.kernel_names())
    for name, mod in sorted(sys.modules.items()):
        if not name.startswith("indoortopo."):
            continue
        for k, v in vars(mod).items():
            if isinstance(v, CPUDispatcher) and v.py_func.__module__ == name:
                key = name[len("indoortopo."):] + "." + k
                if sum(v.stats.cache_misses.values()):
                    out["misses"][key] = [str(s) for s in v.stats.cache_misses]
                if v.signatures:
                    out["hits"].append(key)
                    if key not in registered:
                        out["unregistered"].append(key)
    print(json.dumps(out))
""")


@pytest.fixture(scope="module")
def first_runs(tmp_path_factory):
    """From an empty cache: ``indoortopo rooms`` on the sample, then ``indoortopo compile``."""
    tmp = tmp_path_factory.mktemp("first-run")
    cache = tmp / "cache"
    rooms = _run(["-m", "indoortopo", "rooms", SAMPLE, "-o", str(tmp / "a.gpkg")], cache)
    compiled = _run(["-m", "indoortopo", "compile"], cache)
    return tmp, cache, rooms, compiled


@pytest.fixture(scope="module")
def compiled_only(tmp_path_factory):
    """A cache that only ``indoortopo compile`` filled (as the QGIS plugin's background compile does)."""
    cache = tmp_path_factory.mktemp("compiled-only") / "cache"
    done = _run(["-m", "indoortopo", "compile"], cache)
    assert done.returncode == 0, done.stderr
    return cache


@pytest.mark.slow
def test_first_run_says_it_compiles(first_runs):
    _, _, rooms, _ = first_runs
    assert rooms.returncode == 0, rooms.stderr
    lines = rooms.stderr.splitlines()
    said = [i for i, line in enumerate(lines) if MESSAGE_START in line]
    assert len(said) == 1, rooms.stderr
    heights = [i for i, line in enumerate(lines) if "computing heights" in line]
    assert heights and said[0] < heights[0]  # said before the wait, not after
    assert "100% done" in rooms.stderr


@pytest.mark.slow
def test_compile_command_compiles_every_kernel(first_runs, compiled_only):
    """Every job after ``indoortopo compile`` alone: no kernel compiled again (a signature in KERNELS
    that is not the one the job calls with, e.g. another array layout, is a miss here)."""
    tmp, cache, rooms, compiled = first_runs
    assert compiled.returncode == 0, compiled.stderr
    rest = len(_compile.kernel_names()) - len(_compile.kernel_names(["rooms"]))
    assert f"compiling {rest} of {len(_compile.kernel_names())} kernels" in compiled.stderr
    check = _run(["-c", _CHECK, SAMPLE], compiled_only)
    assert check.returncode == 0, check.stderr
    out = json.loads(check.stdout.splitlines()[-1])
    assert out["cold"] == []
    assert out["misses"] == {}  # every kernel a job calls was in the cache, with the listed types
    assert out["unregistered"] == []
    # the jobs reach nearly every kernel (the rest are fallbacks for rare cases)
    assert set(_compile.kernel_names()) - set(out["hits"]) <= {
        "topology._kernels.basin_boundaries", "topology._furniture._paint", "topology._kernels._relabel"}


@pytest.mark.slow
def test_warm_cache_says_nothing(first_runs):
    tmp, cache, _, _ = first_runs
    rooms = _run(["-m", "indoortopo", "rooms", SAMPLE, "-o", str(tmp / "b.gpkg")], cache)
    assert rooms.returncode == 0, rooms.stderr
    assert MESSAGE_START not in rooms.stderr
    assert "preparing the kernels" not in rooms.stderr
    again = _run(["-m", "indoortopo", "compile"], cache)
    assert f"all {len(_compile.kernel_names())} kernels are compiled already" in again.stderr


def test_compile_refuses_bad_processes(capsys):
    from indoortopo.cli import main
    assert main(["compile", "--processes", "0"]) == 2
    assert "--processes must be at least 1, got 0" in capsys.readouterr().err


def test_compile_refuses_unknown_kernels():
    with pytest.raises(ValueError, match=r"unknown kernels \['_kernels.nope'\]"):
        _compile.compile_kernels(["_kernels.nope"])


def test_plan_shares_the_work_longest_first(monkeypatch):
    monkeypatch.setattr(_compile, "COST", {"a": 5.0, "b": 3.0, "c": 3.0, "d": 2.0})
    parts, longest = _compile._plan(["d", "c", "b", "a"], 2)
    assert parts == [["a", "d"], ["c", "b"]]  # ties keep the order given
    assert longest == _compile._START + 7.0  # a worker starts late
    assert _compile.estimate(["a", "b", "c", "d"], 1) == 13.0
    assert _compile.estimate(["a", "b", "c", "d"], 2) == _compile._START + 7.0
    # this process (first share) has started already: it takes more
    monkeypatch.setattr(_compile, "_START", 2.0)
    assert _compile._plan(["d", "c", "b", "a"], 2, here=True) == ([["a", "b"], ["c", "d"]], 8.0)
    assert _compile.estimate(["a", "b", "c", "d"], 2, here=True) == 8.0


@pytest.mark.slow
def test_compile_here_shares_the_work_with_a_worker(tmp_path):
    """With ``here`` this process compiles the first share (then loaded here), a worker the rest."""
    names = ["topology._furniture._paint", "routing._kernels.trace", "routing._kernels.reset",
             "topology._kernels._flat_pixels"]
    code = textwrap.dedent(f"""
        import json
        from indoortopo import _compile
        names = {names!r}
        _compile.COST.update({{n: 5.0 for n in names}})  # each worth a worker: shares a, c and b, d
        done = _compile.compile_kernels(names, processes=2, here=True)
        here = [n for n in names if _compile._dispatcher(n).overloads]
        print(json.dumps({{"done": sorted(done), "here": here, "cold": _compile.cold(names)}}))
    """)
    proc = _run(["-c", code], tmp_path / "cache")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.splitlines()[-1])
    assert out["done"] == sorted(names)
    assert out["here"] == [names[0], names[2]]  # the others only in the cache, from the worker
    assert out["cold"] == []


def test_groups_name_registered_modules():
    for group, entries in _compile.GROUPS.items():
        # an entry is a module of the registry or one of its kernels (module names have dots)
        assert {e for e in entries if e not in _compile.KERNELS} <= set(_compile.kernel_names()), group
    assert set(_compile.RARE) <= set(_compile.kernel_names())
    assert _compile.kernel_names(["rooms"])[0] == "topology._kernels._chessboard_height"
    assert set(_compile.kernel_names(["route"])) > set(_compile.kernel_names(["rooms"]))


def test_rooms_group_leaves_the_scan_and_rare_kernels_to_their_jobs():
    rooms, scan = set(_compile.kernel_names(["rooms"])), set(_compile.kernel_names(["scan"]))
    assert "topology._scans._room_stats" in scan and not any(n.startswith("topology._scans.") for n in rooms)
    assert rooms.isdisjoint(_compile.RARE)
    assert scan - rooms == {n for n in _compile.kernel_names() if n.startswith("topology._scans.")} | {
        "topology._kernels.basin_boundaries"}
    assert "topology._kernels._basin_tables" in rooms and "topology._trace.trace_rings" in rooms
    assert set(_compile.kernel_names(["rooms", "scan"])) == scan


def test_prepare_says_so_only_when_cold(monkeypatch):
    said, compiled = [], []
    monkeypatch.setattr(_compile, "_ready", set())  # as in a fresh process
    monkeypatch.setattr(_compile, "cold", lambda names=None: list(names or [])[:3])
    monkeypatch.setattr(_compile, "compile_kernels", lambda names, **kw: compiled.append(names) or {})
    _compile.prepare("tree", lambda f, m: said.append(m))
    assert said[0].startswith(MESSAGE_START) and said[0].endswith(" s")
    assert compiled == [_compile.kernel_names(["tree"])[:3]]
    said.clear()
    monkeypatch.setattr(_compile, "cold", lambda names=None: [])
    _compile.prepare("tree", lambda f, m: said.append(m))
    assert said == [] and _compile._ready == {"tree"}
    monkeypatch.setattr(_compile, "cold", lambda names=None: 1 / 0)  # not looked at again
    _compile.prepare("tree", lambda f, m: said.append(m))


_IMPORTS = textwrap.dedent("""
    import sys
    from indoortopo import cli
    {run}
    heavy = ("numpy", "numba", "scipy", "scipy.ndimage", "geopandas", "pandas", "rasterio", "sklearn",
             "dask", "distributed", "matplotlib", "libpysal", "esda")
    print(" ".join(m for m in heavy if m in sys.modules))
""")


def test_cli_imports_nothing_heavy_to_start():
    proc = subprocess.run([sys.executable, "-c", _IMPORTS.format(run="cli._parser().parse_args(['rooms', 'x', '-o', 'y'])")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == []


def test_rooms_command_imports_only_what_it_needs(tmp_path):
    run = f"assert cli.main(['rooms', {SAMPLE!r}, '-o', {str(tmp_path / 'r.gpkg')!r}, '-q']) == 0"
    proc = subprocess.run([sys.executable, "-c", _IMPORTS.format(run=run)], capture_output=True, text=True,
                          timeout=1800)
    assert proc.returncode == 0, proc.stderr
    loaded = set(proc.stdout.split())
    assert {"numpy", "numba", "geopandas", "rasterio"} <= loaded  # it does need these
    assert loaded.isdisjoint({"scipy.ndimage", "sklearn", "dask", "distributed", "matplotlib", "libpysal",
                              "esda"})
