"""Numba's on-disk cache, invalidated by any change to the package's compiled code.

Numba keys a cached function on its own source file only. A kernel that calls a kernel of
another module (the native loop calls the trajectory's ``sample_kernel``, the batched monitors
call ``control_kernel``...) compiles the callee into its own cache entry, so after an edit of the
callee's file alone the caller would load its stale copy. Importing this module (every module of
the package that compiles with ``cache=True`` does, before its first decorator) puts, in front
of numba's cache locators, versions of them that apply to this package's files only and whose
source stamp is a digest of *all* of the package's compiled modules: change any of them and
every kernel of the package compiles afresh; a user's own functions are left to numba's
locators. Installed from a wheel the files never change and the cache lives as long as the
installation.
"""

from __future__ import annotations

import hashlib
import os

from numba.core import caching

__all__ = ["package_stamp"]

_ROOT = os.path.dirname(os.path.abspath(__file__))  # the uuv_mujoco package
_COMPILED_DIRS = ("paper", "vehicle", "plant", "laws", "envs")
_EVERY_FILE = ("paper", "vehicle")  # every file of these (kernels take constants from them)
_STAMP = None


def package_stamp() -> str:
    """sha256 over the names and bytes of every ``.py`` file of ``paper/`` and ``vehicle/`` and of those files of
    ``plant/``, ``laws/``, ``envs/`` that use numba (read once per process: the files do not
    change under a running program). Editing, say, the plant's Python code leaves the cache be."""
    global _STAMP
    if _STAMP is None:
        h = hashlib.sha256()
        for sub in _COMPILED_DIRS:
            folder = os.path.join(_ROOT, sub)
            for name in sorted(os.listdir(folder)) if os.path.isdir(folder) else ():
                if name.endswith(".py"):
                    with open(os.path.join(folder, name), "rb") as f:
                        data = f.read()
                    if sub in _EVERY_FILE or b"numba" in data:
                        h.update(f"{sub}/{name}\0".encode())
                        h.update(data)
        _STAMP = h.hexdigest()
    return _STAMP


def _ours(py_file) -> bool:
    try:
        return os.path.commonpath([os.path.abspath(py_file), _ROOT]) == _ROOT
    except (TypeError, ValueError):
        return False


class _PackageStamp:
    @classmethod
    def from_function(cls, py_func, py_file):
        if not _ours(py_file):
            return None
        return super().from_function(py_func, py_file)

    def get_source_stamp(self):
        return package_stamp()


def _install() -> None:
    classes = caching.CacheImpl._locator_classes
    if any(getattr(c, "_uuv_mujoco", False) for c in classes):
        return
    ours = [type(f"UUVMujoco{base.__name__}", (_PackageStamp, base), {"_uuv_mujoco": True})
            for base in (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator, caching.UserWideCacheLocator)]
    classes[0:0] = ours


_install()
