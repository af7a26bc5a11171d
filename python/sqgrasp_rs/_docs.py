"""Docstrings that quote the core's defaults without writing the numbers a second time."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])


def quote_defaults(func: F, options: Any, names: tuple[str, ...], **others: Any) -> F:
    """``func`` with each ``{name}`` of its docstring replaced by ``options.name`` (an options
    object of the core, made with its defaults) and each ``{other}`` by its value (a core
    constant); a docstring stripped by ``python -OO`` stays absent."""
    if func.__doc__ is not None:
        func.__doc__ = func.__doc__.format(**{k: getattr(options, k) for k in names}, **others)
    return func
