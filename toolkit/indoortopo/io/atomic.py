"""Safe replacement of output files: temporaries, output sets, journal, fault points.

Rules (README "Your data is safe"):

* A writer never leaves a half-written output: it writes into a hidden
  temporary folder beside the destination (same file system), named
  ``.NAME.itmp-PID-TOKEN``, and the finished file replaces the destination
  with one :func:`os.replace`.
* A shapefile *folder* is replaced as a unit: the new set is written into a
  sibling temporary folder, every other entry of the old folder is hard-linked
  into it, and the two folders are exchanged in one ``renameat2(RENAME_EXCHANGE)``
  (two renames and a journal where the kernel or file system lacks it).
* The outputs of one command are one unit (:func:`output_set`): every writer
  inside the block writes its temporaries, and only when the block ends
  without error are they renamed, in a fixed order, after a journal
  ``.indoortopo-journal-PID-TOKEN.json`` listing the renames has been written
  in each folder involved.  A run killed while renaming leaves the journal;
  the next writer in that folder (or the next CLI run naming an output there)
  sees that its process is gone and finishes the renames (rolls forward: all
  temporaries were complete before the journal was written).
* Temporaries and journals carry the pid of the process that made them; a
  later run removes those whose process is gone (or whose pid was reused
  after they were made).

Test hook: with ``INDOORTOPO_FAULT_LOG=FILE`` every fault point (the start and
end of each write, the journal, each rename) is appended to FILE as
``N label``; ``INDOORTOPO_FAULT_AT=N`` stops the process at point N, by
SIGKILL (default) or, with ``INDOORTOPO_FAULT=enospc``, by raising
``OSError(ENOSPC)`` as a full disk would.
"""

import contextlib
import ctypes
import errno
import json
import logging
import os
import re
import secrets
import shutil
import signal
import sqlite3
import stat
import threading
import time
from pathlib import Path

from ..errors import IndoorTopoError, OutputRecoveredWarning, OutputWriteError

__all__ = []

FAULT_AT_ENV = "INDOORTOPO_FAULT_AT"
FAULT_KIND_ENV = "INDOORTOPO_FAULT"
FAULT_LOG_ENV = "INDOORTOPO_FAULT_LOG"

_TAG = ".itmp-"
_TEMP_RE = re.compile(r"^\.(?P<name>.*)\.itmp-(?P<pid>\d+)-[0-9a-f]+o?$")
_JOURNAL_RE = re.compile(r"^\.indoortopo-journal-(?P<pid>\d+)-(?P<tok>[0-9a-f]+)\.json(?P<part>\.part)?$")
#: Temporaries of indoortopo before 0.x named them with tempfile.mkdtemp (no pid).
_LEGACY_RE = re.compile(r"^\.(?P<name>.+)\.[a-z0-9_]{8}\.tmp$")
_LEGACY_AGE = 3600.0

# --------------------------------------------------------------------------- fault hook

_fault_count = 0


def fault_point(label, *, fail=True):
    """Count a fault point; stop here if ``INDOORTOPO_FAULT_AT`` names it (tests).

    ``fail=False``: a point where only a kill can happen (no file is written).
    """
    at = os.environ.get(FAULT_AT_ENV)
    log = os.environ.get(FAULT_LOG_ENV)
    if not at and not log:
        return
    global _fault_count
    _fault_count += 1
    if log:
        with open(log, "a", encoding="utf-8", errors="backslashreplace") as fh:
            fh.write(f"{_fault_count} {label}\n")
    if at and int(at) == _fault_count:
        if os.environ.get(FAULT_KIND_ENV, "kill") == "enospc":
            if not fail:
                return
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), label)
        os.kill(os.getpid(), signal.SIGKILL)


# --------------------------------------------------------------------------- write errors


def _shown(path):
    """``path`` as printable text (bytes that are not UTF-8 as \\xNN)."""
    return os.fsencode(path).decode("utf-8", "backslashreplace")


#: Free space below which a file system counts as full after a write (drivers do not
#: always report a failed write: GDAL 3.6's GeoTIFF driver closes a truncated file).
_FULL_BYTES = 16 * 1024
#: Free space below which a failed write is put down to a full disk.
_FAILED_FULL_BYTES = 1024 * 1024


def disk_full(folder, limit=_FULL_BYTES):
    """Whether the file system of ``folder`` has less than ``limit`` bytes free."""
    try:
        st = os.statvfs(folder)
    except (OSError, AttributeError):
        return False
    blocks = st.f_bfree if hasattr(os, "geteuid") and os.geteuid() == 0 else st.f_bavail
    return st.f_blocks > 0 and blocks * st.f_frsize < limit


def _cause(exc, path=None):
    text = str(exc).strip() or type(exc).__name__
    code = getattr(exc, "errno", None)
    low = text.lower()
    if code == errno.ENOSPC or any(s in low for s in (
            "no space left", "disk is full", "disk full", "free disk space", "not enough space")) or (
            path is not None and disk_full(Path(path).parent, _FAILED_FULL_BYTES)):
        return "the disk is full", "free some space or write to another disk"
    if code == errno.EFBIG or "file too large" in low:
        return "the file is larger than this file system or process allows", "write to another disk"
    if code == errno.EDQUOT or "quota" in low:
        return "the disk quota is exceeded", "free some space or write to another disk"
    if code in (errno.EACCES, errno.EPERM) or "permission denied" in low:
        return "permission denied", "choose a folder you may write to"
    if code == errno.EROFS or "read-only file system" in low:
        return "the file system is read-only", "choose another folder"
    return None, "check the disk and the folder, then run again"


def write_error(path, exc):
    """An :class:`OutputWriteError` naming ``path`` and the cause of ``exc``."""
    cause, fix = _cause(exc, path)
    detail = str(exc).strip() or type(exc).__name__
    what = f"{cause} ({detail})" if cause else detail
    return OutputWriteError(
        f"cannot write {_shown(path)}: {what}; {fix}. Nothing was replaced: an existing "
        f"{_shown(Path(path).name)} is unchanged")


def _foreign_write_failure(exc, path):
    if isinstance(exc, IndoorTopoError):
        return False
    if isinstance(exc, (OSError, sqlite3.Error, UnicodeError)):
        return True
    root = (type(exc).__module__ or "").split(".")[0]
    if root in ("rasterio", "pyogrio", "fiona", "osgeo"):
        return True
    # fiona 1.8 raises a plain RuntimeError("GDAL Error: ...")
    return str(exc).startswith("GDAL Error") or disk_full(Path(path).parent, _FAILED_FULL_BYTES)


_DRIVER_LOGGERS = ("fiona", "rasterio", "pyogrio")


class _Held(logging.Handler):
    def __init__(self):
        super().__init__()
        self.records = []

    def emit(self, record):
        self.records.append(record)


@contextlib.contextmanager
def _held_driver_logs():
    """Hold the drivers' log records during a write; pass them on only if it succeeded.

    Also the "Exception ignored in ..." reports (``sys.unraisablehook``) of a
    driver cleaning up after a failed write (fiona 1.8 on a full disk): the
    user gets one message naming the file and the cause instead.
    """
    import io
    import sys

    held, saved, unraisable = _Held(), [], []
    hook, sys.unraisablehook = sys.unraisablehook, unraisable.append
    printed = io.StringIO()  # Cython prints some of those reports to sys.stderr itself
    stderr, sys.stderr = sys.stderr, printed
    for name in _DRIVER_LOGGERS:
        logger = logging.getLogger(name)
        saved.append((logger, logger.propagate))
        logger.addHandler(held)
        logger.propagate = False
    ok = False
    try:
        yield
        ok = True
    finally:
        sys.unraisablehook, sys.stderr = hook, stderr
        for logger, propagate in saved:
            logger.removeHandler(held)
            logger.propagate = propagate
        if ok:
            for record in held.records:
                logging.getLogger(record.name).handle(record)
            for report in unraisable:
                hook(report)
            stderr.write(printed.getvalue())


@contextlib.contextmanager
def write_errors(path):
    """Turn a failure of the file-writing library into :class:`OutputWriteError`."""
    try:
        with _held_driver_logs():
            yield
    except Exception as exc:
        if _foreign_write_failure(exc, path):
            raise write_error(path, exc) from exc
        raise


# --------------------------------------------------------------------------- stale temporaries

_CLK_TCK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def _boot_time():
    try:
        with open("/proc/stat", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("btime "):
                    return float(line.split()[1])
    except OSError:
        pass
    return None


_BOOT = _boot_time()


def _start_time(pid):
    """Start of process ``pid`` (epoch seconds) from /proc, or None."""
    if _BOOT is None:
        return None
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        return _BOOT + int(fields[19]) / _CLK_TCK
    except (OSError, IndexError, ValueError):
        return None


def _alive(pid, since):
    """Whether process ``pid`` runs and is older than ``since`` (so it made the file)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    except OSError:
        return False
    start = _start_time(pid)
    return start is None or start <= since + 2.0


def _remove(path):
    try:
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()
    except FileNotFoundError:
        pass


_OUR_SUFFIXES = {".gpkg", ".tif", ".tiff", ".json", ".graphml", ".shp", ".shx", ".dbf", ".prj",
                 ".cpg", ".qix", ".sbn", ".sbx", ".png", ".html", ".txt", ".csv", ".md", ".svg",
                 ".pdf", ".joblib", ".gpkg-journal", ".gpkg-wal", ".gpkg-shm", ".aux.xml"}


def _legacy_temp(path):
    """Whether ``path`` is a temporary folder of an older indoortopo (only our kinds of files)."""
    try:
        with os.scandir(path) as it:
            entries = list(it)
        return bool(entries) and all(e.is_file(follow_symlinks=False) and any(
            e.name.lower().endswith(s) for s in _OUR_SUFFIXES) for e in entries)
    except OSError:
        return False


def tidy(folder):
    """Finish interrupted commits and remove stale temporaries in ``folder``.

    Returns the messages describing what was repaired (empty if nothing).
    Entries of live processes are left alone.
    """
    folder = Path(folder)
    try:
        entries = [e for e in os.scandir(folder) if e.name.startswith(".")]
    except OSError:
        return []
    messages = []
    now = time.time()
    for e in entries:
        m = _JOURNAL_RE.match(e.name)
        if m is None:
            continue
        path = Path(e.path)
        try:
            mtime = e.stat(follow_symlinks=False).st_mtime
        except OSError:
            continue
        if _alive(int(m.group("pid")), mtime):
            continue
        if m.group("part"):
            _remove(path)
            continue
        messages += _roll_forward(path)
    for e in entries:
        m = _TEMP_RE.match(e.name)
        try:
            mtime = e.stat(follow_symlinks=False).st_mtime
        except OSError:
            continue
        if m is not None:
            if not _alive(int(m.group("pid")), mtime):
                _remove(Path(e.path))
        elif _LEGACY_RE.match(e.name) and now - mtime > _LEGACY_AGE and _legacy_temp(e.path):
            _remove(Path(e.path))
    return messages


# --------------------------------------------------------------------------- one commit


def _token():
    return secrets.token_hex(4)


def make_temp(near):
    """Create the hidden temporary folder for the output ``near`` (beside it)."""
    near = Path(near)
    name = near.name[:120]
    while True:
        tmp = near.parent / f".{name}{_TAG}{os.getpid()}-{_token()}"
        try:
            os.mkdir(tmp)
            return tmp
        except FileExistsError:
            continue


def _load_libc():
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.renameat2  # noqa: B018  (AttributeError on C libraries without it)
        return libc
    except (OSError, AttributeError, TypeError):
        return None


_libc = _load_libc()


def _exchange(a, b):
    """Swap two paths atomically (Linux renameat2 RENAME_EXCHANGE); False if unsupported."""
    if _libc is None:
        return False
    at_fdcwd, rename_exchange = -100, 2
    rc = _libc.renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    if rc == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(code, os.strerror(code), os.fsdecode(b))


def _link_tree(src, dst):
    """Hard-link every file under ``src`` into ``dst`` (copy where links fail)."""
    def link(s, d):
        try:
            os.link(s, d, follow_symlinks=False)
        except OSError:
            shutil.copy2(s, d, follow_symlinks=False)
    shutil.copytree(src, dst, symlinks=True, copy_function=link)


def _carry_over(old, new, drop):
    """Put every entry of folder ``old`` that ``new`` lacks into ``new`` (hard links)."""
    for e in os.scandir(old):
        if e.name in drop or os.path.lexists(new / e.name):
            continue
        if _TEMP_RE.match(e.name) or _JOURNAL_RE.match(e.name):
            continue
        src, dst = Path(e.path), new / e.name
        if e.is_symlink():
            os.symlink(os.readlink(src), dst)
        elif e.is_dir():
            _link_tree(src, dst)
        else:
            try:
                os.link(src, dst)
            except OSError:
                shutil.copy2(src, dst)


def _ino(path):
    try:
        return os.stat(path, follow_symlinks=False).st_ino
    except FileNotFoundError:
        return None


class _Op:
    """One step of a commit: replace a file, swap a folder in, or delete a stale file."""

    def __init__(self, kind, final, tmp=None, scratch=None, drop=()):
        self.kind, self.final, self.tmp, self.scratch, self.drop = kind, Path(final), tmp, scratch, tuple(drop)
        self.new_ino = _ino(tmp) if kind == "swap" else None

    def to_json(self):
        return {"kind": self.kind, "final": os.fsdecode(self.final),
                "tmp": None if self.tmp is None else os.fsdecode(self.tmp),
                "scratch": None if self.scratch is None else os.fsdecode(self.scratch),
                "drop": list(self.drop), "new_ino": self.new_ino}

    @classmethod
    def from_json(cls, d):
        op = cls.__new__(cls)
        op.kind, op.final = d["kind"], Path(d["final"])
        op.tmp = None if d["tmp"] is None else Path(d["tmp"])
        op.scratch = None if d["scratch"] is None else Path(d["scratch"])
        op.drop, op.new_ino = tuple(d["drop"]), d["new_ino"]
        return op

    def apply(self):
        """Do the step; idempotent, so a journal can redo it after a kill."""
        if self.kind == "file":
            if os.path.lexists(self.tmp):
                os.replace(self.tmp, self.final)
        elif self.kind == "delete":
            if os.path.lexists(self.final) and not os.path.isdir(self.final):
                os.unlink(self.final)
        elif self.kind == "swap":
            self._swap()

    def _swap(self):
        final, tmp = self.final, self.tmp
        if self.new_ino is not None and _ino(final) == self.new_ino:
            _remove(tmp)  # swapped already: tmp holds the old folder, if anything
            return
        if not tmp.is_dir():
            return
        backup = tmp.with_name(tmp.name + "o")
        if final.is_dir():
            _carry_over(final, tmp, self.drop)
            if _exchange(tmp, final):
                _remove(tmp)
                return
            os.rename(final, backup)
        elif not os.path.lexists(final) and backup.is_dir():
            _carry_over(backup, tmp, self.drop)  # killed between the two renames
        os.rename(tmp, final)
        _remove(backup)

    @property
    def single_rename(self):
        return self.kind == "file"

    def discard(self):
        for p in (self.scratch, self.tmp):
            if p is not None:
                _remove(p)

    def finish(self):
        if self.scratch is not None:
            _remove(self.scratch)


def _journal_paths(ops, token):
    folders = sorted({os.fsdecode(op.final.parent) for op in ops})
    return [Path(f) / f".indoortopo-journal-{os.getpid()}-{token}.json" for f in folders]


def _write_journal(path, data):
    part = path.with_name(path.name + ".part")
    with open(part, "w", encoding="utf-8", errors="surrogateescape") as fh:
        json.dump(data, fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(part, path)


def _roll_forward(journal):
    try:
        with open(journal, encoding="utf-8", errors="surrogateescape") as fh:
            data = json.load(fh)
        ops = [_Op.from_json(d) for d in data["ops"]]
    except (OSError, ValueError, KeyError, TypeError):
        _remove(journal)
        return [f"removed an unreadable journal {_shown(journal)}"]
    for op in ops:
        op.apply()
        op.finish()
    for j in data.get("journals", [os.fsdecode(journal)]):
        _remove(Path(j))
    finals = ", ".join(_shown(op.final) for op in ops if op.kind != "delete")
    return [f"an earlier run (pid {data.get('pid')}) was stopped while replacing its outputs; "
            f"finished replacing them, so they are all new: {finals}"]


class _Commit:
    """The outputs of one :func:`output_set` block (or of one writer outside any)."""

    def __init__(self):
        self.ops = []

    def discard(self):
        for op in self.ops:
            op.discard()
        self.ops = []

    def commit(self):
        ops, self.ops = self.ops, []
        if not ops:
            return
        journals = []
        if len(ops) > 1 or not ops[0].single_rename:
            journals = _journal_paths(ops, _token())
            data = {"pid": os.getpid(), "ops": [op.to_json() for op in ops],
                    "journals": [os.fsdecode(j) for j in journals]}
            try:
                fault_point(f"journal {_shown(journals[0])}")
                for j in journals:
                    _write_journal(j, data)
            except OSError as exc:
                for j in journals:
                    _remove(j)
                    _remove(j.with_name(j.name + ".part"))
                for op in ops:
                    op.discard()
                raise write_error(journals[0], exc) from exc
        try:
            for op in ops:
                fault_point(f"rename {_shown(op.final)}")
                op.apply()
        except OSError as exc:
            if not journals:
                for op in ops:
                    op.discard()
                raise write_error(ops[0].final, exc) from exc
            raise OutputWriteError(
                f"stopped while replacing {_shown(op.final)}: {exc}; the journal "
                f"{_shown(journals[0])} records the rest: run the command again (or any "
                "indoortopo writer in that folder) to finish") from exc
        fault_point("journal removed", fail=False)
        for j in journals:
            _remove(j)
        for op in ops:
            op.finish()


class _Stack(threading.local):
    def __init__(self):
        self.sets = []


_stack = _Stack()


@contextlib.contextmanager
def output_set():
    """Commit every output written inside the block (by this thread) together, at its end.

    Nested blocks join the outermost one.  If the block raises, every
    temporary is removed and no output is touched.
    """
    _active = _stack.sets
    if _active:
        yield _active[-1]
        return
    c = _Commit()
    _active.append(c)
    try:
        yield c
    except BaseException:
        c.discard()
        raise
    finally:
        _active.pop()
    c.commit()


def _submit(ops):
    _active = _stack.sets
    if _active:
        _active[-1].ops.extend(ops)
        return
    c = _Commit()
    c.ops = list(ops)
    c.commit()


# --------------------------------------------------------------------------- writers' side


def _report(messages):
    if messages:
        import warnings

        for m in messages:
            warnings.warn(m, OutputRecoveredWarning, stacklevel=4)


def _check_space(tmpdir):
    if disk_full(tmpdir):
        raise OSError(errno.ENOSPC, "no space was left after the file was written, so it may be "
                      "incomplete")


@contextlib.contextmanager
def _temporary(final, near):
    """Yield a new temporary folder for the output ``final`` (named after ``near``, beside it).

    The writes in the block are fault points; a failure of the writing
    library, or a file system left full, becomes :class:`OutputWriteError`;
    on any error the folder is removed.
    """
    tmpdir = make_temp(near)
    try:
        with write_errors(final):
            fault_point(f"write {_shown(final)}")
            yield tmpdir
            fault_point(f"written {_shown(final)}")
            _check_space(tmpdir)
    except BaseException:
        _remove(tmpdir)
        raise


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path to write; it replaces ``path`` when the output set commits.

    The temporary path has the same file name as ``path`` (so drivers that
    look at the suffix pick the right format) inside a hidden temporary
    folder beside ``path``.  The writer must create the file.  Failures of
    the writing library become :class:`OutputWriteError`.
    """
    path = Path(path)
    _report(tidy(path.parent))
    with _temporary(path, path) as tmpdir:
        tmp = tmpdir / path.name
        yield tmp
    if not tmp.is_file():
        _remove(tmpdir)
        raise RuntimeError(f"internal error: the writer did not create {tmp}")
    _submit([_Op("file", path, tmp=tmp, scratch=tmpdir)])


@contextlib.contextmanager
def atomic_folder(folder, stale_names=()):
    """Yield a temporary folder; on commit it replaces ``folder`` as a unit.

    Entries of the old ``folder`` that the new one lacks are kept (hard
    links), except those named in ``stale_names`` (sidecars of the replaced
    files).  The swap is one rename where the kernel can exchange folders.
    """
    folder = Path(folder)
    if folder.is_symlink():  # replace the folder the link points to, keep the link
        folder = Path(os.path.realpath(folder))
    _report(tidy(folder.parent))
    if folder.is_dir():
        _report(tidy(folder))
    with _temporary(folder, folder) as tmpdir:
        yield tmpdir
    _submit([_Op("swap", folder, tmp=tmpdir, drop=stale_names)])


@contextlib.contextmanager
def atomic_files(folder, stale_names=()):
    """Yield a temporary folder; on commit move every file in it into ``folder``.

    For files that share a folder with others (``x.shp`` writes
    ``x_rooms.shp`` ... beside the user's files).  The moves are one journaled
    commit; files of ``folder`` named in ``stale_names`` that are not part
    of the new set are deleted after the moves.
    """
    folder = Path(folder)
    _report(tidy(folder))
    with _temporary(folder, folder / ".set") as tmpdir:
        yield tmpdir
    names = sorted(p.name for p in tmpdir.iterdir())
    ops = [_Op("file", folder / n, tmp=tmpdir / n) for n in names]
    ops += [_Op("delete", folder / n) for n in stale_names if n not in names]
    if not ops:
        _remove(tmpdir)
        return
    ops[-1].scratch = tmpdir
    _submit(ops)


def same_file(a, b):
    """Whether paths ``a`` and ``b`` name the same file or folder (links followed)."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def is_regular(path):
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        return False
