"""The files of a batch run: manifests as a format, plan downloads, the stop marker.

:func:`read_manifest_rows` reads a CSV or YAML manifest into raw rows (what
each row *means* -- plan specs, defaults, ids -- is :mod:`indoortopo.batch`'s);
:func:`download` fetches an ``http(s)://`` plan; :func:`write_stop_marker` /
:func:`stop_requested` / :func:`clear_stop_marker` are the file a batch leaves in
its output folder so that the tasks still running finish without writing.
"""

import contextlib
import os
import shutil
from collections.abc import Mapping
from pathlib import Path

from ..errors import FormatError, InputFileError
from .formats import iter_csv, read_yaml, short_repr

#: Name of the stop marker in a batch output folder.
STOP_MARKER = ".indoortopo-stop"


def blank_cell(v):
    """Whether a manifest cell is empty (None or blank text)."""
    # (a NaN is not blank: '.nan' in a YAML manifest is refused as a number, not ignored)
    return v is None or (isinstance(v, str) and not v.strip())


def read_manifest_rows(path, *, columns):
    """The rows of a CSV or YAML manifest, as read: ``(folder, defaults, [(where, row), ...])``.

    Parameters
    ----------
    path : str or os.PathLike
        ``.csv`` with a header row that has a ``path`` column, or
        ``.yaml``/``.yml`` holding a list of plans (mappings or paths) or a
        mapping ``{"defaults": {...}, "plans": [...]}``.
    columns : sequence of str
        The manifest's columns, named in the message of a header without ``path``.

    Returns
    -------
    folder : pathlib.Path
        The manifest's folder (resolved): relative plan paths start there.
    defaults : dict
        The YAML ``defaults`` mapping, keys lower-cased (empty for CSV).
    rows : list of (str, Mapping)
        Where each row is (``"manifest P, line N"`` / ``"manifest P, plan N"``,
        for messages) and its cells; blank CSV rows are skipped and a YAML
        plan given as a string is ``{"path": string}``.

    A missing manifest raises :class:`InputFileError`; another suffix than
    ``.csv``/``.yaml``/``.yml``, or a malformed file, :class:`FormatError`.
    """
    p = Path(os.fspath(path)).expanduser()
    if not p.is_file():
        raise InputFileError(f"manifest {p} does not exist (or is not a file)")
    base = p.resolve().parent
    suffix = p.suffix.lower()
    rows, defaults = [], {}
    if suffix == ".csv":
        with contextlib.closing(iter_csv(p, what="CSV manifest")) as records:
            fieldnames = next(records)
            if not fieldnames or "path" not in [f.strip().lower() for f in fieldnames]:
                raise FormatError(f"manifest {p} needs a header row with a 'path' column "
                                  f"(columns: {', '.join(columns)})")
            for i, row in records:
                if None in row:
                    raise FormatError(f"manifest {p}, line {i}: more cells than header columns")
                if all(blank_cell(v) for v in row.values()):
                    continue
                rows.append((f"manifest {p}, line {i}", row))
    elif suffix in (".yaml", ".yml"):
        doc = read_yaml(p, what="YAML manifest")
        if isinstance(doc, Mapping):
            extra = sorted(set(doc) - {"defaults", "plans"})
            if extra:
                raise FormatError(f"YAML manifest {p}: unknown key(s) {short_repr(extra, 200)}; "
                                  "use 'defaults' and 'plans'")
            d = doc.get("defaults") or {}
            if not isinstance(d, Mapping):
                raise FormatError(f"YAML manifest {p}: 'defaults' must be a mapping")
            defaults = {str(k).lower(): v for k, v in d.items()}
            doc = doc.get("plans")
        if not isinstance(doc, list):
            raise FormatError(f"YAML manifest {p} must be a list of plans or have a 'plans' list")
        for i, row in enumerate(doc, start=1):
            if isinstance(row, str):
                row = {"path": row}
            if not isinstance(row, Mapping):
                raise FormatError(f"YAML manifest {p}, plan {i}: expected a mapping or a path, "
                                  f"got {type(row).__name__}")
            rows.append((f"manifest {p}, plan {i}", row))
    else:
        raise FormatError(f"manifest {p} must be a .csv or .yaml/.yml file")
    return base, defaults, rows


def download(url, folder):
    """Download ``url`` into ``folder`` (named after the URL's last path part); returns the path.

    Raises
    ------
    InputFileError
        The download failed.
    """
    import urllib.request  # here: it loads http, ssl and email, which only a download needs (0.1 s a command)

    name = Path(url.split("?")[0]).name or "plan"
    target = Path(folder) / name
    try:
        with urllib.request.urlopen(url, timeout=60) as resp, open(target, "wb") as fh:
            shutil.copyfileobj(resp, fh)
    except OSError as exc:
        raise InputFileError(f"cannot download the plan {url}: {exc}") from None
    return target


def stop_requested(folder):
    """Whether the batch writing into ``folder`` was stopped (its stop marker exists)."""
    return (Path(folder) / STOP_MARKER).exists()


def write_stop_marker(folder):
    """Leave the stop marker in ``folder``: running tasks finish without writing."""
    (Path(folder) / STOP_MARKER).write_text("stopped\n", encoding="ascii")


def clear_stop_marker(folder):
    """Remove the stop marker of an earlier, stopped run from ``folder`` (if any)."""
    stop = Path(folder) / STOP_MARKER
    if stop.exists():
        stop.unlink()
