"""The calling convention of a compiled control law, for the native closed loop.

A controller that can run inside the native loop (:mod:`uuv_mujoco.plant.native_loop`) offers
``native()``, returning ``(law, buffer, finish)``:

``law``
    a compiled C function ``void law(double t, const double *ref, const double *x, double *buffer,
    int64_t n_buffer, double *u)`` whose signature the loop can check: a numba ``cfunc`` of
    :data:`LAW_SIGNATURE`, or a ctypes function pointer of
    :data:`uuv_mujoco.native_law.LAW_CTYPES` (same ``argtypes`` and ``restype``). ``ref`` is the
    12 numbers p_d, ṗ_d, p̈_d, p⃛_d (row-major (4, 3), inertial),
    ``x`` the 13 of [p, q, v, ω] (paper frames), ``buffer`` the law's ``n_buffer`` float64 and
    ``u`` the 4 outputs u1 (N), u2 (N m, body) it writes. A bare integer (an address) is refused:
    nothing says what is there, and a wrong one ends the process.
    :class:`uuv_mujoco.native_law.UnsafeAddress` is the explicit escape hatch for an address
    obtained elsewhere, on the caller's word.
``buffer``
    a 1-D, C-contiguous, writeable, aligned float64 ``numpy`` array: the law's parameters and any
    state it keeps between updates. It is used as it is (never copied, so the state the law
    keeps there is the caller's); any other array is refused.
``finish(buffer)``
    called after a native run (or None) to bring the state kept in ``buffer`` back to the object,
    so that it stands where the Python loop would have left it.

The law must check ``n_buffer`` before touching ``buffer``: a law given a shorter buffer than it
needs writes nothing there and signals it with :func:`signal_short_buffer` (u = (NaN, needed,
NaN, NaN)); the run then stops at that update with status ``"failed"`` and a message naming both
lengths (:func:`short_buffer_need`). The package's laws do so; a law that ignores ``n_buffer``
and writes beyond it corrupts memory, which no check outside the law can prevent.

The function must not raise, allocate Python objects or need the GIL: it runs on the loop's
native thread with the GIL released.

This module is the convention itself (numba types and compiled helpers, no I/O);
:mod:`uuv_mujoco.native_law` checks what a controller hands over against it.
"""

from __future__ import annotations

import math

import numba
from numba import types
from numba.extending import intrinsic

__all__ = ["LAW_SIGNATURE", "LAW_C_DECLARATION", "at", "signal_short_buffer", "short_buffer_need"]

LAW_SIGNATURE = types.void(types.float64, types.CPointer(types.float64), types.CPointer(types.float64),
                           types.CPointer(types.float64), types.int64, types.CPointer(types.float64))
#: the C declaration, word for word (an :class:`uuv_mujoco.native_law.UnsafeAddress` acknowledges it)
LAW_C_DECLARATION = ("void law(double t, const double *ref, const double *x, double *buffer, int64_t n_buffer, "
                     "double *u)")


@numba.njit(inline="always")
def signal_short_buffer(u, needed):
    """What a law given fewer than ``needed`` buffer entries answers: u = (NaN, needed, NaN, NaN)."""
    u[0] = math.nan
    u[1] = float(needed)
    u[2] = math.nan
    u[3] = math.nan


def short_buffer_need(u4, n_buffer: int):
    """The length a law said it needs (:func:`signal_short_buffer`) in its answer ``u4``, or None."""
    u1, need, a, b = (float(v) for v in u4)
    if math.isnan(u1) and math.isnan(a) and math.isnan(b) and math.isfinite(need) and need == int(need) \
            and need > n_buffer:
        return int(need)
    return None


@intrinsic
def at(typingctx, ptr, offset):
    """``ptr + offset`` for a ``CPointer(float64)`` (to take ``numba.carray`` views inside a buffer)."""
    sig = ptr(ptr, offset)

    def codegen(context, builder, signature, args):
        return builder.gep(args[0], [args[1]])

    return sig, codegen
