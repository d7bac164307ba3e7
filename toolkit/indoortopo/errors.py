"""Exceptions raised by indoortopo.

Every error the toolkit raises on purpose derives from :class:`IndoorTopoError`,
and each subclass also derives from the builtin exception it means, so callers
can catch either (``except ValueError`` keeps working), in the manner of
``rasterio.errors``.  Messages name the offending argument or file and say
what to do about it.

A message can name an argument as data rather than as text, so that each
front end says it in its own words: build it with :class:`Message` from
strings and :class:`Arg` references.  Its text (``str(exc)``) names the
Python argument (``free_threshold=250``, ``invert=True``); the command line
renders the same message with the flag the user typed (``--free-threshold
250``, ``--invert``) and the QGIS plugin with the parameter's label, through
:func:`render`.
"""

__all__ = [
    "IndoorTopoError",
    "InputFileError",
    "FormatError",
    "BandError",
    "FloorplanError",
    "ArgumentError",
    "OutputPathError",
    "MemoryLimitError",
    "CancelledError",
    "OutputWriteError",
    "OutputRecoveredWarning",
    "Arg",
    "Message",
    "render",
]

class _NO_VALUE:  # noqa: N801 - a sentinel that pickles as itself (errors cross to Dask workers)
    """No value given to an :class:`Arg`."""


class Arg:
    """A reference to an argument inside a :class:`Message`.

    Parameters
    ----------
    name : str
        The Python (keyword) argument, e.g. ``"free_threshold"``.
    value : object, optional
        The value the message talks about (given, or to give); without it the
        argument itself is meant (``pass free_threshold=``).
    fmt : str, optional
        Format spec of ``value`` in the message (e.g. ``"g"``); default ``str``.
    bare : bool, optional
        Spell the argument without ``=`` in Python (``raise snap_tolerance``).

    Examples
    --------
    >>> str(Arg("free_threshold", 250.0, fmt="g")), str(Arg("invert", True)), str(Arg("pixel_size"))
    ('free_threshold=250', 'invert=True', 'pixel_size=')
    """

    __slots__ = ("name", "value", "fmt", "bare")

    def __init__(self, name, value=_NO_VALUE, *, fmt="", bare=False):
        self.name, self.value, self.fmt, self.bare = name, value, fmt, bare

    @property
    def has_value(self):
        return self.value is not _NO_VALUE

    def value_text(self):
        """The value as the message shows it (None without a value)."""
        return format(self.value, self.fmt) if self.has_value else None

    def __str__(self):
        if self.has_value:
            return f"{self.name}={self.value_text()}"
        return self.name if self.bare else f"{self.name}="

    def __repr__(self):
        return f"Arg({self.name!r}" + (f", {self.value!r}" if self.has_value else "") + ")"


class Message(str):
    """An error message made of text and :class:`Arg` references; as a str, it names them in Python.

    Examples
    --------
    >>> m = Message("pixel size ", Arg("pixel_size", 0.5, fmt="g"), " conflicts; remove ", Arg("pixel_size"))
    >>> str(m)
    'pixel size pixel_size=0.5 conflicts; remove pixel_size='
    >>> m.render(lambda a: "--pixel-size" + (f" {a.value_text()}" if a.has_value else ""))
    'pixel size --pixel-size 0.5 conflicts; remove --pixel-size'
    """

    def __new__(cls, *parts):
        self = super().__new__(cls, "".join(map(str, parts)))
        self.parts = parts
        return self

    @property
    def arguments(self):
        """The :class:`Arg` references, in order."""
        return tuple(p for p in self.parts if isinstance(p, Arg))

    def render(self, spell):
        """The message with every :class:`Arg` as ``spell(arg)`` says it (None: the Python spelling)."""
        return "".join(p if not isinstance(p, Arg) else (spell(p) or str(p)) for p in self.parts)


def _message(exc):
    """The :class:`Message` of an exception raised with one, else None."""
    message = exc.args[0] if len(exc.args) == 1 else None
    return message if isinstance(message, Message) else None


def render(exc, spell):
    """``str(exc)`` with the arguments it names spelled by ``spell(arg) -> str or None``.

    A front end passes its own ``spell`` (flag, parameter label); an argument
    it has no name for keeps its Python spelling, and so does a message made
    of plain text.
    """
    message = _message(exc)
    return message.render(spell) if message is not None else str(exc)


class IndoorTopoError(Exception):
    """Root of every error raised by indoortopo."""

    @property
    def arguments(self):
        """The arguments the message names as :class:`Arg` references (see :class:`Message`)."""
        message = _message(self)
        return message.arguments if message is not None else ()


class InputFileError(IndoorTopoError, FileNotFoundError):
    """An input file is missing or cannot be opened."""


class FormatError(IndoorTopoError, ValueError):
    """A file's format is unsupported or its content is malformed."""


class BandError(IndoorTopoError, ValueError):
    """The raster band to read is ambiguous or does not exist."""


class FloorplanError(IndoorTopoError, ValueError):
    """A floorplan is unusable: no free pixel, all free, wrong shape or type."""


class ArgumentError(IndoorTopoError, ValueError):
    """An argument has an invalid value (out of range, wrong shape, unknown name)."""


class OutputPathError(IndoorTopoError, ValueError):
    """An output path cannot be written (missing folder, unknown driver)."""


class MemoryLimitError(IndoorTopoError, MemoryError):
    """The estimated working memory of a job exceeds what the machine has."""


class CancelledError(IndoorTopoError, RuntimeError):
    """A long job was cancelled through its progress callback."""


class OutputWriteError(OutputPathError, OSError):
    """Writing an output failed (disk full, file too large, permission); nothing was replaced."""


class OutputRecoveredWarning(UserWarning):
    """An earlier run was stopped while replacing its outputs; this run finished the job."""
