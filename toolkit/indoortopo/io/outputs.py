"""Output paths: validation before any work, clash checks between outputs and inputs, atomic replacement.

Owns :func:`check_output_path`, :func:`vector_driver`, :func:`check_output_set`,
:func:`recover_outputs`, :func:`atomic_output`, :func:`write_bytes_atomic` and
the read-only look into an existing GeoPackage (:func:`gpkg_contents`).  The
temporary-file and journal machinery is :mod:`indoortopo.io.atomic`.
"""

import glob
import os
from pathlib import Path

from ..errors import ArgumentError, OutputPathError
from .atomic import atomic_path, same_file, tidy


_OUTPUT_SUFFIXES = {
    "vector": (".gpkg", ".shp"),
    "raster": (".tif", ".tiff"),
    "json": (".json",),
    "text": (".txt", ".csv", ".md"),
    "png": (".png",),
    "graph": (".json", ".graphml"),
    "html": (".html", ".htm"),
    "svg": (".svg",),
    "pdf": (".pdf",),
    "model": (".joblib",),
}

# Sidecar files that describe a shapefile's content and would be stale (wrong
# CRS, encoding or spatial index) beside a rewritten one.
_SHAPEFILE_SIDECARS = (".shp", ".shx", ".dbf", ".prj", ".cpg", ".qix", ".sbn", ".sbx")

def _output_path(path):
    try:
        p = Path(os.fspath(path)).expanduser()
    except TypeError:
        raise ArgumentError(f"output path must be a str or os.PathLike, got {path!r}") from None
    if not str(path).strip():
        raise OutputPathError("output path is empty; give a file name")
    try:
        os.fsencode(p).decode("utf-8")
    except UnicodeError:
        shown = os.fsencode(p).decode("utf-8", "backslashreplace")
        raise OutputPathError(
            f"the output name {shown} is not valid UTF-8 (GDAL, GeoPackage and QGIS need UTF-8 "
            "file names); rename it with letters your system writes as UTF-8") from None
    return p


def vector_driver(path):
    """OGR driver for a vector output path.

    Parameters
    ----------
    path : str or os.PathLike
        ``.gpkg`` file, ``.shp`` file, or a folder (existing, or a new path
        without suffix) for one shapefile per layer.

    Returns
    -------
    str
        ``"GPKG"`` or ``"ESRI Shapefile"``.

    Raises
    ------
    OutputPathError
        Any other suffix.

    Examples
    --------
    >>> vector_driver("rooms.gpkg"), vector_driver("out/rooms.shp"), vector_driver("out/shapes")
    ('GPKG', 'ESRI Shapefile', 'ESRI Shapefile')
    """
    p = _output_path(path)
    suffix = p.suffix.lower()
    if suffix == ".gpkg":
        return "GPKG"
    if suffix == ".shp" or suffix == "" or p.is_dir():
        return "ESRI Shapefile"
    raise OutputPathError(
        f"cannot tell the vector format of {p}: use a .gpkg file (GeoPackage), a .shp file "
        "or a folder (Shapefile)"
    )


def check_output_path(path, kind):
    """Validate an output path before any work is done.

    Parameters
    ----------
    path : str or os.PathLike
        Where the output will go.
    kind : {"vector", "raster", "json", "text", "png", "graph", "html", "svg", "pdf", "model"}
        What is written: vector ``.gpkg``/``.shp``/folder, raster
        ``.tif``/``.tiff``, ``.json``, text ``.txt``/``.csv``/``.md``,
        ``.png``, a graph ``.json``/``.graphml``, ``.html``, ``.svg``,
        ``.pdf``, a saved model ``.joblib``.

    Returns
    -------
    pathlib.Path
        The path, with ``~`` expanded.

    Raises
    ------
    OutputPathError
        Unknown suffix, missing or unwritable folder, or a folder where a
        file is expected.
    ArgumentError
        Unknown ``kind``.
    """
    if kind not in _OUTPUT_SUFFIXES:
        raise ArgumentError(f"kind={kind!r} is unknown; use one of {', '.join(_OUTPUT_SUFFIXES)}")
    p = _output_path(path)
    if kind == "vector":
        driver = vector_driver(p)
        folder_output = driver == "ESRI Shapefile" and p.suffix.lower() != ".shp"
        if folder_output and p.exists() and not p.is_dir():
            raise OutputPathError(f"{p} is a file; shapefile output needs a folder or a .shp path")
        if not folder_output and p.is_dir():
            raise OutputPathError(f"output {p} is a folder; give a file name ending in .gpkg or .shp")
    else:
        allowed = _OUTPUT_SUFFIXES[kind]
        if p.is_dir():
            raise OutputPathError(f"output {p} is a folder; give a file name ending in {' or '.join(allowed)}")
        if p.suffix.lower() not in allowed:
            raise OutputPathError(f"{kind} output {p} must end in {' or '.join(allowed)}")
    folder = p.parent
    if not folder.is_dir():
        raise OutputPathError(
            f"cannot write {p}: the folder {folder} does not exist; create it or choose another path"
        )
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputPathError(f"cannot write {p}: the folder {folder} is not writable; choose another path")
    return p


def _claim(kind, p):
    """What an output of ``kind`` at ``p`` writes: ("file", p), ("dir", p), ("prefix", folder, stem_)."""
    if kind == "vector":
        suffix = p.suffix.lower()
        if suffix == ".shp":
            return ("prefix", p.parent, p.stem + "_")
        if suffix != ".gpkg":
            return ("dir", p)
    if kind == "folder":
        return ("container", p)
    return ("file", p)


def _real(p):
    return Path(os.path.realpath(p))


def _clashes(claim, path):
    """Whether writing ``claim`` would write over (or into) ``path``."""
    what, target = claim[0], claim[1]
    if what != "prefix" and (same_file(target, path) or _real(target) == _real(path)):
        return True
    if what == "dir":
        return _real(target) in _real(path).parents
    if what == "prefix":
        rp = _real(path)
        return (rp.parent == _real(target) and rp.name.startswith(claim[2])
                and rp.suffix.lower() in _SHAPEFILE_SIDECARS)
    return False


def _shown_path(p):
    return os.fsencode(p).decode("utf-8", "backslashreplace")


def check_output_set(outputs, inputs=(), *, overwrite=None, overwrite_name="--overwrite"):
    """Refuse, before any work, outputs that would destroy an input or each other.

    Parameters
    ----------
    outputs : iterable of (str, path, str)
        ``(name, path, kind)``: the name the user gave it (``"--labels"``,
        ``"OUTPUT"``), the path, and ``"vector"`` (``.gpkg``, ``.shp`` or a
        shapefile folder), ``"folder"`` (a folder that receives several
        files) or ``"file"``.
    inputs : iterable of (str, path)
        ``(name, path)`` of every file or folder the command reads.
    overwrite : bool or None
        ``False``: refuse to replace an existing shapefile set or folder
        (``True`` allows it; ``None`` does not check).
    overwrite_name : str
        How the user says "overwrite" (for the message).

    Raises
    ------
    ArgumentError
        An output is an input (same file, also through links; a shapefile
        set or folder holding an input), two outputs are one file, or an
        existing shapefile set without ``overwrite``.
    OutputPathError
        An existing ``.gpkg`` output that is not a GeoPackage.

    Examples
    --------
    >>> check_output_set([("--labels", "a.tif", "file")], [("PLAN", "a.tif")])
    Traceback (most recent call last):
    ...
    indoortopo.errors.ArgumentError: --labels is the input PLAN (a.tif): an output may never be an input; give --labels another file name
    """
    outs = [(name, _output_path(path), kind) for name, path, kind in outputs if path is not None]
    ins = [(name, Path(os.fspath(path))) for name, path in inputs if path is not None]
    for name, p, kind in outs:
        claim = _claim(kind, p)
        for iname, ip in ins:
            if _clashes(claim, ip):
                inside = "" if _real(ip) == _real(p) else f" would write over {_shown_path(ip)}, which is"
                raise ArgumentError(
                    f"{name}{inside} is the input {iname} ({_shown_path(ip)}): an output may never "
                    f"be an input; give {name} another {'folder' if claim[0] == 'dir' else 'file'} name")
    for i, (name, p, kind) in enumerate(outs):
        for name2, p2, kind2 in outs[i + 1:]:
            if _clashes(_claim(kind, p), p2) or _clashes(_claim(kind2, p2), p):
                raise ArgumentError(
                    f"{name} and {name2} name the same file ({_shown_path(p2)}); give each "
                    "output its own file")
    for name, p, kind in outs:
        claim = _claim(kind, p)
        if claim[0] == "file" and kind == "vector":
            gpkg_contents(p)
        if overwrite is False and claim[0] in ("dir", "prefix"):
            if claim[0] == "dir":
                old = sorted(p.glob("*.shp")) if p.is_dir() else []
            else:
                old = sorted(q for q in p.parent.glob(glob.escape(claim[2]) + "*")
                             if q.suffix.lower() == ".shp")
            if old:
                names = ", ".join(q.name for q in old[:4]) + (" ..." if len(old) > 4 else "")
                where = f"the folder {_shown_path(p)}" if claim[0] == "dir" else _shown_path(p.parent)
                raise ArgumentError(
                    f"{name}: {where} already holds a shapefile set ({names}); add "
                    f"{overwrite_name} to replace it (other files in the folder are kept), or "
                    "choose another name")


def recover_outputs(paths):
    """Finish interrupted commits and remove stale temporaries where ``paths`` are written.

    Returns the messages about what was repaired (an earlier run that was
    killed while replacing its outputs); empty when there was nothing.
    """
    folders = []
    for path in paths:
        if path is None:
            continue
        p = _output_path(path)
        folders.append(p.parent)
        if p.is_dir():
            folders.append(p)
    messages, seen = [], set()
    for f in folders:
        key = os.path.realpath(f)
        if key not in seen:
            seen.add(key)
            messages += tidy(f)
    return messages


def atomic_output(path, kind):
    """Context manager giving a temporary path that replaces ``path`` on success.

    For writers outside this module (e.g. a matplotlib figure).  The path is
    validated with :func:`check_output_path` at once (before any work); the
    temporary file has the same name inside a hidden folder beside ``path``.
    The block must create it.  If the block raises, nothing is left behind.

    Parameters
    ----------
    path : str or os.PathLike
        Final output path.
    kind : str
        As for :func:`check_output_path`.

    Returns
    -------
    context manager yielding pathlib.Path

    Examples
    --------
    >>> with atomic_output("preview.png", "png") as tmp:  # doctest: +SKIP
    ...     fig.savefig(tmp)
    """
    return atomic_path(check_output_path(path, kind))


def write_bytes_atomic(path, data, *, kind):
    """Write ``data`` (bytes, or str as UTF-8) to ``path`` atomically: the one writer of finished content.

    The path is checked with :func:`check_output_path` first; the bytes go
    into a temporary file beside ``path`` that replaces it when the output set
    commits (at once outside :func:`output_set`), so a failure leaves the old
    file or nothing, never a half-written one.

    Parameters
    ----------
    path : str or os.PathLike
        Final output path.
    data : bytes or str
        The whole content (e.g. a rendered PNG or SVG); a str is written as
        UTF-8, line endings as given (encoded inside the write, so a string
        that cannot be encoded fails as a write, leaving nothing).
    kind : str
        As for :func:`check_output_path` (``"png"``, ``"svg"``, ``"html"``, ...).

    Returns
    -------
    pathlib.Path
        The path, with ``~`` expanded.

    Examples
    --------
    >>> write_bytes_atomic("preview.png", png_bytes, kind="png")  # doctest: +SKIP
    PosixPath('preview.png')
    """
    p = check_output_path(path, kind)
    if not isinstance(data, (bytes, bytearray, memoryview, str)):
        raise ArgumentError(f"data must be bytes or str, got {type(data).__name__}")
    with atomic_path(p) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data.encode("utf-8") if isinstance(data, str) else data)
    return p


def gpkg_contents(path):
    """``{table name: data_type}`` of an existing GeoPackage (``{}`` if ``path`` does not exist).

    Raises
    ------
    OutputPathError
        ``path`` exists but is not a GeoPackage, or another program has
        unsaved changes in it (a ``-wal`` file beside it).
    """
    import sqlite3

    p = Path(path)
    if not os.path.lexists(p) or (p.is_file() and p.stat().st_size == 0):
        return {}  # nothing to keep (an empty file: e.g. made by a "save as" dialog)
    shown = os.fsencode(p).decode("utf-8", "backslashreplace")
    wal = p.with_name(p.name + "-wal")
    if wal.is_file() and wal.stat().st_size > 0:
        raise OutputPathError(
            f"{shown} is open in another program (QGIS?) with unsaved changes ({wal.name} "
            "exists); close it there and run again, or write to another file")
    if not p.is_file():
        raise OutputPathError(f"output {shown} exists and is not a file; choose another name")
    try:
        con = sqlite3.connect(_ro_uri(p), uri=True)
        try:
            rows = con.execute("SELECT table_name, data_type FROM gpkg_contents").fetchall()
        finally:
            con.close()
    except sqlite3.Error as exc:
        raise OutputPathError(
            f"output {shown} exists and is not a GeoPackage ({exc}); indoortopo adds its layers "
            "to an existing GeoPackage and never deletes a file it did not make: move or delete "
            "it yourself, or choose another name") from None
    return {str(name): str(kind) for name, kind in rows}


def _ro_uri(p):
    return p.resolve().as_uri() + "?mode=ro"
