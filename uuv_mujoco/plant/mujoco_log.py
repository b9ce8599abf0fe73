"""MuJoCo's warnings while plants are open: kept on the plant that caused them, not in the log file.

MuJoCo 4.0.1 sends every warning to its log handler. The default handler calls the legacy hook
``mju_user_warning`` if one is set; otherwise it appends the message to ``MUJOCO_LOG.TXT`` in
the current directory and prints it on stderr. The Python binding does not expose
``mju_setLogHandler``; it exposes ``mujoco.set_mju_user_warning`` / ``get_mju_user_warning``
(and the default handler's settings as ``mujoco.MjLogConfig.get()`` / ``.set()``: console,
file, file path). While at least one plant is registered, :func:`install` puts :func:`_handler`
on that hook, so MuJoCo neither writes the file nor prints:

* a warning raised inside a plant's call into MuJoCo (its ``step``, ``set_state`` or
  construction: the Python frame that called MuJoCo is one of those methods) goes to that
  plant, ``plant._mujoco_message(text)``, which keeps it with the simulation time;
* any other warning (an ``mjData`` that is not a plant's) goes to the handler that was set
  before the plants (a Python callable or a native function); with none, to the ``logging``
  logger ``uuv_mujoco.mujoco`` at WARNING.

MuJoCo counts warnings in ``mjData.warning`` whatever the handler, and calls it only for the
first of each kind per ``mjData`` (a count at 0). The last plant to close restores the handler
that was set before the first, unless someone replaced ours meanwhile: theirs is then left.
The handler must never raise: an exception escaping into MuJoCo aborts the process.
"""

from __future__ import annotations

import ctypes
import logging
import sys

import mujoco

__all__ = ["install", "uninstall", "installed", "claim_calls_from"]

logger = logging.getLogger("uuv_mujoco.mujoco")

_CLAIMANTS: set = set()  # code objects of the methods whose calls into MuJoCo are a plant's
_NATIVE_WARNING = ctypes.CFUNCTYPE(None, ctypes.c_char_p)
# while installed: (how to restore, the previous handler, its raw pointer, our raw pointer)
_saved = None


def mujoco_libraries():
    """``ctypes.CDLL``s through which MuJoCo's C symbols resolve, best first: the binding's
    extension modules (they link ``libmujoco``, so a lookup through them finds the very library
    the binding uses, on Linux and macOS), then the library files beside the binding (Windows)."""
    import importlib
    from pathlib import Path

    paths = []
    for module in ("mujoco._callbacks", "mujoco._functions"):
        try:
            paths.append(importlib.import_module(module).__file__)
        except (ImportError, AttributeError):
            continue
    folder = Path(mujoco.__file__).parent
    for pattern in ("libmujoco*.so*", "libmujoco*.dylib", "mujoco*.dll"):
        paths.extend(str(p) for p in sorted(folder.glob(pattern)))
    for path in paths:
        try:
            yield ctypes.CDLL(path)
        except (OSError, TypeError):
            continue


def find_global(name: str):
    """A ctypes view of one of MuJoCo's global pointers (``mjcb_passive``, ``mju_user_warning``),
    or None where it cannot be found (:func:`mujoco_libraries`)."""
    for lib in mujoco_libraries():
        try:
            return ctypes.c_void_p.in_dll(lib, name)
        except (OSError, ValueError, AttributeError, TypeError):
            continue
    return None


_RAW = find_global("mju_user_warning")


def claim_calls_from(*functions) -> None:
    """Warnings raised while one of ``functions`` (methods of a plant class, with ``self`` the
    plant) is the Python frame calling MuJoCo go to ``self._mujoco_message``."""
    for f in functions:
        _CLAIMANTS.add(f.__code__)


def _handler(msg):
    try:
        caller = sys._getframe(1)  # the Python frame that called into MuJoCo (C frames have none)
        if caller.f_code in _CLAIMANTS:
            plant = caller.f_locals.get("self")
            if plant is not None:
                plant._mujoco_message(str(msg))
                return
        _forward(str(msg))
    except BaseException:  # noqa: BLE001 - raising here would abort the process inside MuJoCo
        try:
            logger.exception("uuv_mujoco could not handle MuJoCo's warning %r", msg)
        except BaseException:  # noqa: BLE001
            pass


def _forward(msg: str) -> None:
    saved = _saved
    kind, previous, previous_raw = saved[:3] if saved is not None else ("none", None, None)
    if kind == "python":
        previous(msg)
    elif kind in ("ctypes", "raw"):
        _NATIVE_WARNING(previous_raw)(msg.encode())
    else:
        logger.warning("MuJoCo: %s", msg)


def installed() -> bool:
    """Whether MuJoCo's warnings currently come to this module."""
    return _saved is not None and _ours_in_place(_saved)


def _ours_in_place(saved) -> bool:
    if mujoco.get_mju_user_warning() is not _handler:
        return False
    return _RAW is None or _RAW.value == saved[3]


def _address(f):
    try:
        return ctypes.cast(f, ctypes.c_void_p).value
    except (ctypes.ArgumentError, TypeError):
        return None


def install() -> None:
    """Route MuJoCo's warnings here (called when the first plant registers)."""
    global _saved, _RAW
    if _saved is not None:
        return
    previous = mujoco.get_mju_user_warning()
    previous_raw = _RAW.value if _RAW is not None else None
    mujoco.set_mju_user_warning(_handler)
    ours_raw = _RAW.value if _RAW is not None else None
    if _RAW is not None and not ours_raw:  # not the global the binding sets: do not trust it
        _RAW = previous_raw = ours_raw = None
    # What was there: the binding's getter reports only what was set through it, the raw pointer
    # is what MuJoCo calls (for any Python callable: the binding's one trampoline, ours_raw).
    if _RAW is None:
        kind = "python" if previous is not None else "none"
    elif previous is not None and previous_raw == ours_raw:
        kind = "python"
    elif previous is not None and previous_raw and _address(previous) == previous_raw:
        kind = "ctypes"  # a native function set through the binding
    elif previous_raw:
        kind = "raw"  # a native function written into the global outside the binding
    else:
        kind = "none"
    _saved = (kind, previous, previous_raw, ours_raw)


def uninstall() -> None:
    """Put back the handler that was set before :func:`install` (called when the last plant
    closes); if another was set since, leave that one."""
    global _saved
    saved = _saved
    if saved is None:
        return
    _saved = None
    if not _ours_in_place(saved):
        return
    kind, previous, previous_raw, _ = saved
    if kind in ("python", "ctypes"):
        mujoco.set_mju_user_warning(previous)
    else:
        mujoco.set_mju_user_warning(None)
        if kind == "raw":
            _RAW.value = previous_raw
