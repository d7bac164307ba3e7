"""Benchmark of the first run on a machine and of a quick start after it (issue 19, part 3).

Each measurement starts from an empty numba cache (a fresh temporary
``NUMBA_CACHE_DIR``), in processes of their own, as a new user's first run:

1. cold ``indoortopo demo``: compiling what the rooms job needs (in parallel,
   the command's process and a worker per further CPU, after saying so) and
   the job itself; target <= 25 s;
2. ``indoortopo compile`` from an empty cache, with the compile time of each
   kernel (wall and CPU seconds of its worker);
3. warm ``indoortopo rooms`` on the bundled sample, end to end; target
   <= 1.5 s, printed with a reference measured in the same run (a process
   that imports numpy, numba, rasterio and geopandas and does nothing else);
4. the first *Rooms and doors* run in QGIS after the plugin's background
   compile (``benchmarks/_qgis_first_run.py`` in the Debian/QGIS Python, when
   it is there); target <= 5 s.

Timings on a shared machine vary: each is measured ``--repeat`` times and
printed as a range, with the CPU seconds of the processes, which depend less
on what else the machine runs.  Targets are printed, not asserted.

Usage: python benchmarks/startup.py [--repeat 3] [--no-qgis]
"""

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOOLKIT = ROOT / "toolkit"
sys.path.insert(0, str(TOOLKIT))

from indoortopo import _compile  # noqa: E402
from indoortopo.synthetic import sample_path  # noqa: E402

DEBIAN_PYTHON = ROOT / ".venv-debian" / "bin" / "python"
if not DEBIAN_PYTHON.exists():
    DEBIAN_PYTHON = Path("/work/main/.venv-debian/bin/python")


def _env(cache, extra_path=()):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    env["PYTHONPATH"] = os.pathsep.join([str(TOOLKIT), *map(str, extra_path)]
                                        + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def timed(cmd, env):
    """Run ``cmd``; (wall seconds, CPU seconds of it and its children, completed process)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed:\n{proc.stderr[-3000:]}")
    return wall, cpu, proc


def span(values):
    return f"{min(values):.2f}-{max(values):.2f}" if len(values) > 1 else f"{values[0]:.2f}"


def ratio(value, target):
    return f"{value / target:.2f} x the target {target:g} s"


def cold_demo(repeat):
    walls, cpus = [], []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            wall, cpu, proc = timed([sys.executable, "-m", "indoortopo", "demo", "-o", f"{tmp}/out"],
                                    _env(f"{tmp}/cache"))
            assert _compile.MESSAGE.split("{")[0] in proc.stderr, proc.stderr
            walls.append(wall)
            cpus.append(cpu)
    return walls, cpus


def compile_all(repeat):
    walls, cpus, per = [], [], {}
    line = re.compile(r"compiled (\S+) \(([\d.]+) s\)")
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            wall, cpu, proc = timed([sys.executable, "-m", "indoortopo", "compile"], _env(f"{tmp}/cache"))
            walls.append(wall)
            cpus.append(cpu)
            for name, secs in line.findall(proc.stderr):
                per.setdefault(name, []).append(float(secs))
    return walls, cpus, per


def warm_rooms(repeat):
    with tempfile.TemporaryDirectory() as tmp:
        env = _env(f"{tmp}/cache")
        timed([sys.executable, "-m", "indoortopo", "compile"], env)
        rooms = [timed([sys.executable, "-m", "indoortopo", "rooms", str(sample_path()), "-o",
                        f"{tmp}/r{i}.gpkg", "-q"], env)[0] for i in range(repeat)]
        imports = [timed([sys.executable, "-c", "import numpy, numba, rasterio, geopandas"], env)[0]
                   for _ in range(repeat)]
    return rooms, imports


def qgis_first_run(repeat):
    script = ROOT / "benchmarks" / "_qgis_first_run.py"
    if not DEBIAN_PYTHON.exists():
        return None
    walls = []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            env = _env(f"{tmp}/cache", [ROOT / "plugin", "/usr/share/qgis/python/plugins"])
            env.update(QT_QPA_PLATFORM="offscreen", QGIS_CUSTOM_CONFIG_PATH=f"{tmp}/qgis",
                       XDG_RUNTIME_DIR=tmp, PROJ_DATA="/usr/share/proj")
            _, _, proc = timed([str(DEBIAN_PYTHON), str(script), str(sample_path()), tmp], env)
            m = re.search(r"background compile ([\d.]+) s, first rooms run ([\d.]+) s", proc.stdout)
            walls.append((float(m.group(1)), float(m.group(2))))
    return walls


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-qgis", action="store_true", help="skip the QGIS measurement")
    args = ap.parse_args()
    n = len(_compile.kernel_names())
    print(f"startup benchmark: {n} kernels, {os.cpu_count()} CPUs, {args.repeat} runs each, "
          "every run from an empty numba cache\n")

    walls, cpus = cold_demo(args.repeat)
    print(f"1. cold `indoortopo demo`: {span(walls)} s wall ({ratio(min(walls), 25)} for the best run), "
          f"{span(cpus)} CPU s")

    walls, cpus, per = compile_all(args.repeat)
    print(f"2. `indoortopo compile` (all {n}): {span(walls)} s wall, {span(cpus)} CPU s; per kernel "
          "(wall s in its worker, slowest first):")
    for name, secs in sorted(per.items(), key=lambda kv: -min(kv[1]))[:15]:
        print(f"     {name:36s} {span(secs)}")
    print(f"     ... and {max(0, len(per) - 15)} more under {min(min(v) for v in per.values()):.2f}-"
          f"{sorted(min(v) for v in per.values())[-16] if len(per) > 15 else 0:.2f} s")

    rooms, imports = warm_rooms(args.repeat)
    print(f"3. warm `indoortopo rooms` on the sample: {span(rooms)} s wall ({ratio(min(rooms), 1.5)}); "
          f"a process importing numpy, numba, rasterio and geopandas only: {span(imports)} s, "
          f"so the rooms command is {min(rooms) / min(imports):.2f} x that")

    if args.no_qgis:
        return
    q = qgis_first_run(args.repeat)
    if q is None:
        print(f"4. QGIS: skipped ({DEBIAN_PYTHON} not found)")
    else:
        print(f"4. QGIS, plugin loaded into an empty cache: background compile {span([a for a, _ in q])} s, "
              f"then the first Rooms and doors run {span([b for _, b in q])} s "
              f"({ratio(min(b for _, b in q), 5)})")


if __name__ == "__main__":
    main()
