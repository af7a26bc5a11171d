"""Input normalisation shared by the public functions: numpy float64, checked shapes."""

from __future__ import annotations

import numbers
import os
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError

#: numpy's kinds of real numbers (bool, signed, unsigned, float); complex and text are refused.
REAL_KINDS = "biuf"


def as_float_array(value: Any, name: str, error: type[Exception] = InputError) -> np.ndarray:
    """``value`` as a C-contiguous float64 array, or ``error`` saying why it is not numeric:
    None, text, complex numbers (numpy would drop their imaginary part) and ragged lists."""
    if isinstance(value, np.ndarray) and value.dtype.kind in REAL_KINDS:
        return np.ascontiguousarray(value, dtype=np.float64)
    if value is None:
        raise error(f"{name} must be numeric, got None")
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in REAL_KINDS + "O":
            raise TypeError(f"{raw.dtype} values are not real numbers")
        arr = raw.astype(np.float64)
    except (TypeError, ValueError) as exc:
        raise error(f"{name} must be numeric, got {type(value).__name__}: {exc}") from exc
    return np.ascontiguousarray(arr)


def as_points(value: Any, name: str = "points", error: type[Exception] = InputError) -> np.ndarray:
    """An (N, 3) float64 array."""
    arr = as_float_array(value, name, error)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise error(f"{name} must have shape (N, 3), got {arr.shape}")
    return arr


def as_vector(value: Any, size: int, name: str, error: type[Exception] = InputError) -> np.ndarray:
    """A flat float64 array of ``size`` finite entries."""
    arr = as_float_array(value, name, error).reshape(-1)
    if arr.size != size:
        raise error(f"{name} needs {size} entries, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise error(f"{name} must be finite, got {arr.tolist()}")
    return arr


def as_pose(value: Any, name: str = "pose", error: type[Exception] = InputError) -> np.ndarray:
    """A 4x4 float64 matrix (rigidity is checked by the core)."""
    arr = as_float_array(value, name, error)
    if arr.shape != (4, 4):
        raise error(f"{name} must be a 4x4 matrix, got shape {arr.shape}")
    return arr


#: Integer arguments cross into the core as 32-bit counts.
COUNT_LIMIT = 2**32


def as_count(value: Any, name: str, error: type[Exception] = InputError) -> int:
    """A whole number in 0..2**32 as a Python int (the core checks its own range); ``error``
    for a bool, a fraction, a negative or a huge value instead of an OverflowError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise error(f"{name} must be a whole number, got {value!r}")
    count = int(value)
    if not 0 <= count < COUNT_LIMIT:
        raise error(f"{name} must be a whole number in 0..2**32, got {count}")
    return count


def as_real(value: Any, name: str, error: type[Exception] = InputError) -> float:
    """A real number as a Python float (NaN and inf pass: the core checks the range); ``error``
    for text, None, arrays and the like instead of a TypeError or ValueError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise error(f"{name} must be a number, got {value!r}")
    return float(value)


def as_options(value: Any, cls: type, name: str = "options") -> Any:
    """``value`` if it is a ``cls`` (one of the options classes), ``cls()`` for None, else an
    InputError naming the class wanted."""
    if value is None:
        return cls()
    if not isinstance(value, cls):
        raise InputError(f"{name} must be sg.{cls.__name__}, got {type(value).__name__}")
    return value


def as_list(value: Any, name: str) -> list[Any]:
    """The items of an iterable as a list (an InputError for a non-iterable)."""
    try:
        return list(value)
    except TypeError:
        raise InputError(f"{name} must be a sequence, got {type(value).__name__}") from None


def as_flag(value: Any, name: str) -> bool:
    """True or False (numpy's too); an InputError for anything else."""
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def check_file(path: Path, error: type[Exception], missing: str = "no such file") -> None:
    """``error`` unless ``path`` names a regular file: ``missing`` when nothing is there, "not
    a regular file" for a folder or the like, "cannot be read" when the file system refuses
    the name (one too long, say)."""
    try:
        found, regular = path.exists(), path.is_file()
    except OSError as exc:
        raise error(f"{str(path)[:200]}: cannot be read: {exc.strerror}") from None
    if not found:
        raise error(f"{path}: {missing}")
    if not regular:
        raise error(f"{path}: not a regular file")


def as_path(value: Any, name: str) -> Path:
    """A file path from a str or path-like (an InputError for anything else)."""
    if not isinstance(value, (str, os.PathLike)):
        raise InputError(f"{name} must be a file path, got {type(value).__name__}")
    return Path(value)
