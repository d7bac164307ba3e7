"""Exceptions raised by indoortopo.

Every error the toolkit raises on purpose derives from :class:`IndoorTopoError`,
and each subclass also derives from the builtin exception it means, so callers
can catch either (``except ValueError`` keeps working), in the manner of
``rasterio.errors``.  Messages name the offending argument or file and say
what to do about it.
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
]


class IndoorTopoError(Exception):
    """Root of every error raised by indoortopo."""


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
