"""Packed buffer layouts: every ``C_*``, ``O_*``, ``B_*`` offset computed from one field list.

A kernel's packed array (a law's ``cfg``, ``out`` and native buffer, the passive callback's
parameters) is declared once as a tuple of ``(name, length)`` fields; :func:`offsets` lays them
end to end. The results are bound to module constants at import, which numba freezes into the
compiled code as it does any global integer. ``tests/test_layouts.py`` checks that every module's
constants are the offsets of its field list.
"""

from __future__ import annotations

__all__ = ["offsets"]


def offsets(fields: tuple) -> tuple:
    """(offset of each field, ..., total length) for ``fields`` = ((name, length), ...) laid end to end."""
    out = []
    n = 0
    for name, length in fields:
        if not (isinstance(length, int) and length >= 1):
            raise ValueError(f"layout field {name!r}: length must be a positive int, got {length!r}")
        out.append(n)
        n += length
    return (*out, n)
