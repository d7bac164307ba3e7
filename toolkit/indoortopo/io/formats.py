"""Small file formats: the bounded YAML loader, JSON, CSV tables, text, graphs, checksums, value checks.

Owns :func:`read_yaml` (size and alias-expansion limits), :func:`read_json`,
:func:`read_joblib` / :func:`write_joblib` (saved models), :func:`read_table`, :func:`write_json`, :func:`write_text`, :func:`write_graph`,
:func:`existing_path`, :func:`file_checksum` / :func:`dataset_checksum`, and the
helpers that name bad values in messages (:func:`short_repr`,
:func:`finite_number`).
"""

import hashlib
import json
import math
import os
from pathlib import Path

import numpy as np

from ..errors import ArgumentError, FormatError, InputFileError
from .memory import format_bytes
from .outputs import atomic_output, check_output_path, write_bytes_atomic


def existing_path(path, what, *, hint=""):
    """``path`` as an existing :class:`pathlib.Path` (a file or a folder).

    Parameters
    ----------
    path : str or os.PathLike
    what : str
        What the path is, for the messages (e.g. ``"events file"``).
    hint : str, optional
        Appended to the message of a missing path (e.g. how to make it).

    Raises
    ------
    ArgumentError
        ``path`` is not a path.
    InputFileError
        Nothing exists at ``path``: ``"{what} {path} does not exist{hint}"``.

    Examples
    --------
    >>> existing_path("no-such-file.gpkg", "room layer")
    Traceback (most recent call last):
    ...
    indoortopo.errors.InputFileError: room layer no-such-file.gpkg does not exist
    """
    try:
        p = Path(os.fspath(path)).expanduser()
    except TypeError:
        raise ArgumentError(f"{what} must be a path (str or os.PathLike), got {path!r}") from None
    if not p.exists():
        raise InputFileError(f"{what} {p} does not exist{hint}")
    return p


def read_table(path, *, what="table"):
    """Read a CSV or text table (any delimiter pandas sniffs) as a pandas DataFrame.

    Raises
    ------
    InputFileError
        No such file.
    FormatError
        Not a table: ``"cannot read {what} {path} as CSV: ..."``.
    """
    p = existing_path(path, what)
    import pandas as pd

    try:
        return pd.read_csv(p, sep=None, engine="python")
    except Exception as exc:  # pandas raises many kinds (ParserError, UnicodeDecodeError, ...)
        raise FormatError(f"cannot read {what} {p} as CSV: {exc}") from None


def read_json(path, *, what="JSON file"):
    """Read a UTF-8 JSON file (as :func:`write_json` writes it).

    A missing file raises :class:`InputFileError`; an unreadable one, or
    one that is not JSON, :class:`FormatError` (``"cannot read {what}
    {path} as JSON: ..."``).
    """
    p = existing_path(path, what)
    try:
        with open(p, encoding="utf-8") as fh:
            return json.load(fh)
    except (OSError, ValueError) as exc:  # ValueError: JSONDecodeError, UnicodeDecodeError
        raise FormatError(f"cannot read {what} {p} as JSON: {exc}") from None


def parse_json_file(path, *, kind="JSON"):
    """Parse the UTF-8 JSON file ``path`` (a building file, a GeoJSON layer, ...).

    A file that is not UTF-8 JSON raises :class:`FormatError` ``"{path} is
    not valid {kind}: ..."``; the caller checks that the file exists.
    """
    p = Path(path)
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except ValueError as exc:  # JSONDecodeError, UnicodeDecodeError
        raise FormatError(f"{p} is not valid {kind}: {exc}") from None


def iter_csv(path, *, what):
    """Read a UTF-8 CSV file with a header row, row by row.

    Yields the header (list of column names, or None for an empty file)
    first, then ``(line number, {column: value})`` for each row (as
    :class:`csv.DictReader` gives it; line 1 is the header).  Undecodable
    text or bad CSV raises :class:`FormatError` ``"cannot read the {what}
    {path}: ..."`` where it is met.  Close the generator when stopping early
    (``contextlib.closing``).
    """
    import csv

    p = Path(path)
    try:
        with open(p, newline="", encoding="utf-8-sig") as fh:
            reader = csv.DictReader(fh)
            yield reader.fieldnames
            for i, row in enumerate(reader, start=2):
                yield i, row
    except (UnicodeDecodeError, csv.Error) as exc:
        raise FormatError(f"cannot read the {what} {p}: {exc}") from None


#: Largest YAML file :func:`read_yaml` parses, in bytes.  ROS map YAMLs and
#: building files are a few hundred bytes, a manifest of 10 000 plans about
#: 1 MiB; larger files are refused before they are parsed.
YAML_MAX_BYTES = 8 * 2**20

#: Most nodes a YAML document may hold once its aliases (``*name``) are
#: expanded (each scalar, list and mapping is a node).  Shared anchors such
#: as ``<<: *defaults`` count once per use; a "billion laughs" document,
#: whose few lines expand to 10**9 nodes, is refused.
YAML_MAX_NODES = 2_000_000


def _yaml_children(node):
    import yaml

    if isinstance(node, yaml.MappingNode):
        return [x for pair in node.value for x in pair]
    if isinstance(node, yaml.SequenceNode):
        return node.value
    return ()


def _yaml_expanded_nodes(root, limit, name):
    """Nodes of the YAML graph ``root`` with every alias expanded (FormatError above ``limit``)."""
    memo, open_ = {}, set()
    stack = [(root, False)]
    while stack:
        node, finished = stack.pop()
        key = id(node)
        if finished:
            open_.discard(key)
            n = 1 + sum(memo[id(c)] for c in _yaml_children(node))
            if n > limit:
                raise FormatError(
                    f"{name} expands to more than {limit} values through its aliases (*name) "
                    "(a 'billion laughs' document?); refused: write the values out or use fewer aliases")
            memo[key] = n
            continue
        if key in memo:
            continue
        if key in open_:
            raise FormatError(f"{name} has an alias (*name) inside its own anchor (&name), a value "
                              "that contains itself; refused")
        open_.add(key)
        stack.append((node, True))
        stack.extend((c, False) for c in _yaml_children(node) if id(c) not in memo)
    return memo[id(root)]


def read_yaml(path, *, what="YAML file"):
    """Read a YAML file safely and within bounds: the one YAML reader of indoortopo.

    Parameters
    ----------
    path : str or os.PathLike
    what : str
        What the file is, for the messages (e.g. ``"ROS map YAML"``).

    Returns
    -------
    object
        The document as plain Python values (``yaml.safe_load`` types: no
        ``!!python`` tags).  An empty file gives None.

    Raises
    ------
    InputFileError
        No such file.
    FormatError
        Not UTF-8, not YAML, several documents, larger than
        :data:`YAML_MAX_BYTES`, or more than :data:`YAML_MAX_NODES` values
        once its aliases are expanded, or an alias inside its own anchor.

    Notes
    -----
    The limits bound the time and memory of a hostile file: the size is
    checked before reading, the expanded node count on the composed node
    graph (shared nodes counted by memoisation, so the check is linear in
    the file, not in the expansion) before any Python value is built.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "map.yaml"
    >>> _ = f.write_text("image: map.pgm\\nresolution: 0.05\\norigin: [0, 0, 0]\\n")
    >>> read_yaml(f)["origin"]
    [0, 0, 0]
    """
    import yaml

    p = existing_path(path, what)
    name = f"{what} {p}"
    try:
        size = p.stat().st_size
        if size > YAML_MAX_BYTES:
            raise FormatError(
                f"{name} has {format_bytes(size)}, more than the {format_bytes(YAML_MAX_BYTES)} a "
                "YAML file may have here; refused (is it the right file?)")
        with open(p, "rb") as fh:
            text = fh.read(YAML_MAX_BYTES + 1).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FormatError(f"{name} is not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise InputFileError(f"cannot read {name}: {exc.strerror or exc}") from None
    loader_class = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    loader = loader_class(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _yaml_expanded_nodes(node, YAML_MAX_NODES, name)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise FormatError(f"{name} is not valid YAML: {_short(str(exc), 400)}") from None
    except RecursionError:
        raise FormatError(f"{name} nests its values too deeply; refused") from None
    finally:
        loader.dispose()


def _short(text, limit=200):
    """``text`` cut to ``limit`` characters (with "...")."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


_REPR = None


def short_repr(value, limit=80):
    """A repr of ``value`` for a message, bounded in length and in the work it takes.

    Long strings, lists and mappings are elided (:mod:`reprlib`), so a
    hostile value (a huge or self-referencing list from a YAML file) is
    quoted in a bounded time.

    Examples
    --------
    >>> short_repr(list(range(100)))
    '[0, 1, 2, 3, 4, 5, ...]'
    >>> short_repr("x" * 1000, limit=20)
    "'xxxxxxxxxxxxxxxx..."
    """
    global _REPR
    if _REPR is None:
        import reprlib

        r = reprlib.Repr()
        r.maxlevel = 3
        r.maxstring = r.maxother = 60
        r.maxlist = r.maxtuple = r.maxdict = r.maxset = r.maxfrozenset = r.maxdeque = r.maxarray = 6
        _REPR = r
    return _short(_REPR.repr(value), limit)


def finite_number(value, key, where, *, integer=False):
    """``value`` as a finite float (or int), else FormatError naming ``where`` and ``key``.

    For numbers read from files: ``where`` names the file (and row), ``key``
    the field.  Booleans, text, NaN and infinities are refused.

    Examples
    --------
    >>> finite_number(0.05, "resolution", "map.yaml")
    0.05
    >>> finite_number(float("inf"), "origin x", "map.yaml")
    Traceback (most recent call last):
    ...
    indoortopo.errors.FormatError: map.yaml: 'origin x' must be a finite number, got inf
    """
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
    if ok:
        try:
            f = float(value)
        except OverflowError:  # an int beyond the float range
            f = math.inf
        if math.isfinite(f):
            if not integer:
                return f
            if isinstance(value, (int, np.integer)) or f.is_integer():
                return int(value)
    kind = "an integer" if integer else "a finite number"
    raise FormatError(f"{where}: '{key}' must be {kind}, got {short_repr(value)}")


def _sha256(files):
    h = hashlib.sha256()
    for f in files:
        with open(f, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()


def file_checksum(path):
    """SHA-256 (hex) of a file's bytes, read in 1 MiB blocks.

    Raises
    ------
    InputFileError
        No such file.
    """
    return _sha256([existing_path(path, "file")])


def dataset_checksum(path):
    """SHA-256 (hex) of a vector dataset: a file, a shapefile set or a folder.

    A ``.shp`` path hashes its ``.shp``, ``.dbf``, ``.shx`` and ``.prj``
    files, a folder every file in it (sorted by name), anything else the
    file itself (as :func:`file_checksum`).
    """
    p = existing_path(path, "vector dataset")
    if p.is_dir():
        files = sorted(f for f in p.iterdir() if f.is_file())
    elif p.suffix.lower() == ".shp":
        files = sorted(f for f in p.parent.glob(p.stem + ".*")
                       if f.suffix.lower() in (".shp", ".dbf", ".shx", ".prj"))
    else:
        files = [p]
    return _sha256(files)


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON serialisable")


def write_json(path, obj):
    """Write ``obj`` as UTF-8 JSON (indent 2) atomically.

    numpy scalars and arrays, paths and sets are converted; NaN and
    infinity are refused (JSON has no such values).

    Returns
    -------
    pathlib.Path
    """
    p = check_output_path(path, "json")
    try:
        text = json.dumps(obj, indent=2, ensure_ascii=False, allow_nan=False, default=_json_default)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(
            f"cannot write {p} as JSON: {exc}; convert the value (NaN/infinity to None)"
        ) from None
    return write_bytes_atomic(p, text + "\n", kind="json")


def write_text(path, text, *, kind="text"):
    """Write a string as UTF-8 text atomically (line endings kept as given).

    ``kind`` is the output kind checked by :func:`check_output_path`
    (``"text"``; ``"graph"`` for GraphML).

    Returns
    -------
    pathlib.Path
    """
    p = check_output_path(path, kind)
    if not isinstance(text, str):
        raise ArgumentError(f"text must be a str, got {type(text).__name__}")
    return write_bytes_atomic(p, text, kind=kind)


def write_joblib(path, obj, *, kind="model", compress=3):
    """Write ``obj`` as a joblib (pickle) file atomically; ``kind`` as for :func:`check_output_path`.

    Returns
    -------
    pathlib.Path
    """
    import joblib  # lazy: joblib (and what it pickles) is only needed for saved models

    with atomic_output(path, kind) as tmp:
        joblib.dump(obj, tmp, compress=compress)
    return Path(os.fspath(path)).expanduser()


def read_joblib(path, *, what="model file"):
    """The object in a joblib file (library version warnings silenced: the caller checks versions).

    Raises
    ------
    InputFileError
        No such file (``"{what} {path} does not exist"``).
    FormatError
        Not a joblib file (``"cannot read {path} as a {what}: ..."``).
    """
    import warnings

    import joblib  # lazy: joblib (and what it pickles) is only needed for saved models

    p = existing_path(path, what)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # sklearn's version warning: the caller checks versions
            return joblib.load(p)
    except Exception as exc:
        raise FormatError(f"cannot read {p} as a {what}: {exc}") from None


def write_graph(path, graph):
    """Write a graph (e.g. a :class:`~indoortopo.topology.tree.ComponentTree`) as JSON or GraphML.

    The suffix decides: ``.json`` writes ``graph.to_dict()``, ``.graphml``
    writes ``graph.to_graphml()``.  Atomic like every writer here.

    Returns
    -------
    pathlib.Path
    """
    p = check_output_path(path, "graph")
    if p.suffix.lower() == ".graphml":
        return write_text(p, graph.to_graphml(), kind="graph")
    return write_json(p, graph.to_dict())
