"""The calling convention of a compiled control law, for the native closed loop.

A controller that can run inside the native loop (:mod:`uuv_mujoco.plant.native_loop`) offers
``native()``, returning ``(law, buffer, finish)``:

``law``
    a compiled C function ``void law(double t, const double *ref, const double *x, double *buffer,
    int64_t n_buffer, double *u)`` whose signature the loop can check: a numba ``cfunc`` of
    :data:`LAW_SIGNATURE`, or a ctypes function pointer of :data:`LAW_CTYPES` (same ``argtypes``
    and ``restype``). ``ref`` is the 12 numbers p_d, ṗ_d, p̈_d, p⃛_d (row-major (4, 3), inertial),
    ``x`` the 13 of [p, q, v, ω] (paper frames), ``buffer`` the law's ``n_buffer`` float64 and
    ``u`` the 4 outputs u1 (N), u2 (N m, body) it writes. A bare integer (an address) is refused:
    nothing says what is there, and a wrong one ends the process. :class:`UnsafeAddress` is the
    explicit escape hatch for an address obtained elsewhere, on the caller's word.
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
"""

from __future__ import annotations

import ctypes
import math

import numba
import numpy as np
from numba import types
from numba.extending import intrinsic

from ..control import ControllerError

__all__ = ["LAW_SIGNATURE", "LAW_CTYPES", "LAW_C_DECLARATION", "NativeLawError", "UnsafeAddress", "at",
           "law_address", "checked_buffer", "checked_native", "signal_short_buffer", "short_buffer_need"]

LAW_SIGNATURE = types.void(types.float64, types.CPointer(types.float64), types.CPointer(types.float64),
                           types.CPointer(types.float64), types.int64, types.CPointer(types.float64))
_PD = ctypes.POINTER(ctypes.c_double)
LAW_CTYPES = ctypes.CFUNCTYPE(None, ctypes.c_double, _PD, _PD, _PD, ctypes.c_int64, _PD)
#: the C declaration an :class:`UnsafeAddress` must acknowledge, word for word
LAW_C_DECLARATION = ("void law(double t, const double *ref, const double *x, double *buffer, int64_t n_buffer, "
                     "double *u)")


class NativeLawError(ControllerError):
    """A controller's ``native()`` hands over something the native loop cannot call safely."""


class UnsafeAddress:
    """A raw C function address for the native loop, taken **unchecked**, on the caller's word.

    Nothing can verify what lies at an address: a wrong one (not a function, another signature,
    a function since freed) ends the process with a segmentation fault or corrupts memory. Use
    it only for a function compiled outside numba and ctypes whose lifetime you control, and
    acknowledge the convention by passing ``signature_ack=LAW_C_DECLARATION`` (the text itself).
    """

    __slots__ = ("address",)

    def __init__(self, address: int, *, signature_ack: str):
        if signature_ack != LAW_C_DECLARATION:
            raise NativeLawError("UnsafeAddress: signature_ack must be the text of "
                                 f"uuv_mujoco.paper.native_abi.LAW_C_DECLARATION ({LAW_C_DECLARATION!r})")
        if type(address) is not int or address <= 0:
            raise NativeLawError(f"UnsafeAddress: the address must be a positive int, got {address!r}")
        self.address = address

    def __repr__(self):
        return f"UnsafeAddress({self.address:#x})"


def _ctypes_matches(fn) -> bool:
    want = LAW_CTYPES._argtypes_
    have = getattr(fn, "argtypes", None)
    return (fn.restype is None and have is not None and len(have) == len(want)
            and all(a is b for a, b in zip(have, want)))


def law_address(law, where: str = "native()") -> int:
    """The address of ``law`` (a numba ``cfunc`` or ctypes function of this convention, or an
    :class:`UnsafeAddress`); anything else raises :class:`NativeLawError`, one line."""
    from numba.core.ccallback import CFunc

    if isinstance(law, UnsafeAddress):
        return law.address
    if isinstance(law, CFunc):
        if law._sig != LAW_SIGNATURE:
            raise NativeLawError(f"{where}: the numba cfunc {law.__name__} has the signature {law._sig}, not "
                                 f"uuv_mujoco.paper.native_abi.LAW_SIGNATURE ({LAW_SIGNATURE})")
        return int(law.address)
    if isinstance(law, ctypes._CFuncPtr):
        if not _ctypes_matches(law):
            have = [getattr(a, "__name__", repr(a)) for a in (law.argtypes or ())]
            raise NativeLawError(f"{where}: the ctypes function has argtypes {have} and restype {law.restype!r}, "
                                 "not those of uuv_mujoco.paper.native_abi.LAW_CTYPES "
                                 "(double, double*, double*, double*, int64, double*) -> None")
        address = ctypes.cast(law, ctypes.c_void_p).value
        if not address:
            raise NativeLawError(f"{where}: the ctypes function is a NULL pointer")
        return int(address)
    raise NativeLawError(
        f"{where}: the law must be a compiled function whose signature can be checked (a numba cfunc of "
        "uuv_mujoco.paper.native_abi.LAW_SIGNATURE or a ctypes LAW_CTYPES function), got "
        f"{type(law).__name__} {law!r:.40}; a bare address is refused (UnsafeAddress is the explicit, unsafe "
        "escape hatch)")


def checked_buffer(buf, where: str = "native()") -> np.ndarray:
    """``buf`` itself if it is a 1-D, C-contiguous, writeable, aligned, native-order float64
    array; otherwise :class:`NativeLawError` (it is never copied: the law's state is kept there)."""
    if not isinstance(buf, np.ndarray):
        raise NativeLawError(f"{where}: the buffer must be a numpy float64 array, got {type(buf).__name__}")
    wrong = []
    if buf.dtype != np.float64 or not buf.dtype.isnative:
        wrong.append(f"dtype {buf.dtype.str}, not float64")
    if buf.ndim != 1:
        wrong.append(f"{buf.ndim}-D, not 1-D")
    if not buf.flags.c_contiguous:
        wrong.append("not C-contiguous")
    if not buf.flags.writeable:
        wrong.append("not writeable")
    if not buf.flags.aligned:
        wrong.append("not aligned")
    if wrong:
        raise NativeLawError(f"{where}: the buffer is {', '.join(wrong)}: the law keeps its state there, so it is "
                             "used as it is and never copied (give np.ascontiguousarray(buf, dtype=np.float64))")
    return buf


def checked_native(got, where: str = "native()"):
    """``native()``'s answer checked: ``(address, buffer, finish)``, or :class:`NativeLawError`."""
    if not (isinstance(got, tuple) and len(got) == 3):
        raise NativeLawError(f"{where} must return (law, buffer, finish) or None, got {type(got).__name__}")
    law, buf, finish = got
    address = law_address(law, where)
    buf = checked_buffer(buf, where)
    if finish is not None and not callable(finish):
        raise NativeLawError(f"{where}: finish must be callable or None, got {type(finish).__name__}")
    return address, buf, finish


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
