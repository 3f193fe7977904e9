"""The exception classes of thermal_vpr.

Every error the library raises is a :class:`ThermalVprError`, and also the built-in class a
Python user would catch for it: :class:`ValueError` for bad arguments, :class:`OSError` for
files (missing, unreadable, corrupt, or built with another vocabulary) and
:class:`RuntimeError` for ONNX Runtime. The message is the Rust library's.
"""


class ThermalVprError(Exception):
    """Base class of every error raised by thermal_vpr."""


class InvalidArgumentError(ThermalVprError, ValueError):
    """A bad argument: an invalid parameter, image, descriptor array or empty input."""


class FileError(ThermalVprError, OSError):
    """A file that cannot be read or written (``filename`` names it, and ``errno`` is the
    system's error number, where known)."""

    def __str__(self) -> str:
        # The library's message (it names the file), not OSError's "[Errno N] ..." form.
        return str(self.args[0]) if len(self.args) == 1 else super().__str__()


class CorruptFileError(FileError):
    """A file that was read but is not what it should be: bad magic, truncated, failed
    checksum, an undecodable image, an invalid dataset or model."""


class VocabularyMismatchError(FileError):
    """A database or loop-detector state built with another vocabulary."""


class OnnxRuntimeError(ThermalVprError, RuntimeError):
    """ONNX Runtime could not be loaded or failed to run a model."""
