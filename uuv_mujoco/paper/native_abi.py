"""The calling convention of a compiled control law, for the native closed loop.

A controller that can run inside the native loop (:mod:`uuv_mujoco.plant.native_loop`) offers
``native()``, returning ``(address, buffer, finish)``:

``address``
    of a C function ``void law(double t, const double *ref, const double *x, double *buffer,
    double *u)`` (:data:`LAW_SIGNATURE`; a numba ``cfunc`` of it gives ``.address``), with
    ``ref`` the 12 numbers p_d, ṗ_d, p̈_d, p⃛_d (row-major (4, 3), inertial), ``x`` the 13 of
    [p, q, v, ω] (paper frames), and ``u`` the 4 outputs u1 (N), u2 (N m, body) it writes;
``buffer``
    a C-contiguous float64 array: the law's parameters and any state it keeps between updates;
``finish(buffer)``
    called after a native run (or None) to bring the state kept in ``buffer`` back to the object,
    so that it stands where the Python loop would have left it.

The function must not raise, allocate Python objects or need the GIL: it runs on the loop's
native thread with the GIL released.
"""

from __future__ import annotations

from numba import types
from numba.extending import intrinsic

__all__ = ["LAW_SIGNATURE", "at"]

LAW_SIGNATURE = types.void(types.float64, types.CPointer(types.float64), types.CPointer(types.float64),
                           types.CPointer(types.float64), types.CPointer(types.float64))


@intrinsic
def at(typingctx, ptr, offset):
    """``ptr + offset`` for a ``CPointer(float64)`` (to take ``numba.carray`` views inside a buffer)."""
    sig = ptr(ptr, offset)

    def codegen(context, builder, signature, args):
        return builder.gep(args[0], [args[1]])

    return sig, codegen
