"""A controller's compiled form, checked against the calling convention before the native loop runs it.

:mod:`uuv_mujoco.paper.native_abi` states the convention (:data:`LAW_SIGNATURE`); this module
checks what a controller's ``native()`` hands over: a numba ``cfunc`` of that signature, a
ctypes function of :data:`LAW_CTYPES`, or an explicit :class:`UnsafeAddress`; a buffer that is
1-D, C-contiguous, writeable and aligned float64 (used as it is, never copied); a ``finish``
that is callable or None. Anything else is a :class:`NativeLawError` of one line, before a
single step.
"""

from __future__ import annotations

import ctypes

import numpy as np

from .control import ControllerError
from .paper.native_abi import LAW_C_DECLARATION, LAW_SIGNATURE

__all__ = ["LAW_CTYPES", "NativeLawError", "UnsafeAddress", "law_address", "checked_buffer", "checked_native"]

_PD = ctypes.POINTER(ctypes.c_double)
#: the ctypes form of :data:`~uuv_mujoco.paper.native_abi.LAW_SIGNATURE`
LAW_CTYPES = ctypes.CFUNCTYPE(None, ctypes.c_double, _PD, _PD, _PD, ctypes.c_int64, _PD)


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
                                 "not those of uuv_mujoco.native_law.LAW_CTYPES "
                                 "(double, double*, double*, double*, int64, double*) -> None")
        address = ctypes.cast(law, ctypes.c_void_p).value
        if not address:
            raise NativeLawError(f"{where}: the ctypes function is a NULL pointer")
        return int(address)
    raise NativeLawError(
        f"{where}: the law must be a compiled function whose signature can be checked (a numba cfunc of "
        "uuv_mujoco.paper.native_abi.LAW_SIGNATURE or a ctypes uuv_mujoco.native_law.LAW_CTYPES function), got "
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
