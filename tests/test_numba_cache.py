"""The package's kernels are cached under a stamp of all its compiled modules (uuv_mujoco/_numba_cache.py)."""

from __future__ import annotations

import shutil

import numba
from numba.core.caching import FunctionCache

from uuv_mujoco import _numba_cache as numba_cache
from uuv_mujoco.paper import fast


def _locator(dispatcher):
    return FunctionCache(dispatcher.py_func)._impl.locator


def test_the_packages_kernels_use_the_package_stamp():
    loc = _locator(fast.control_kernel)
    assert getattr(type(loc), "_uuv_mujoco", False), type(loc)
    assert loc.get_source_stamp() == numba_cache.package_stamp()


def test_a_users_function_keeps_numbas_own_stamp(tmp_path, monkeypatch):
    mod = tmp_path / "user_mod.py"
    mod.write_text("import numba\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import user_mod

    loc = _locator(user_mod.f)
    assert not getattr(type(loc), "_uuv_mujoco", False), type(loc)
    assert loc.get_source_stamp() != numba_cache.package_stamp()
    assert isinstance(user_mod.f, numba.core.registry.CPUDispatcher)


def test_the_stamp_follows_every_compiled_module_and_only_those(tmp_path, monkeypatch):
    root = tmp_path / "uuv_mujoco"
    for sub in ("paper", "plant", "laws", "envs"):
        shutil.copytree(f"{numba_cache._ROOT}/{sub}", root / sub, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(numba_cache, "_ROOT", str(root))

    def stamp():
        monkeypatch.setattr(numba_cache, "_STAMP", None)
        return numba_cache.package_stamp()

    s0 = stamp()
    assert s0 == stamp()
    (root / "plant" / "mujoco_plant.py").write_text((root / "plant" / "mujoco_plant.py").read_text() + "# edit\n")
    assert stamp() == s0  # the plant's Python code: no kernel there
    (root / "paper" / "trajectory.py").write_text((root / "paper" / "trajectory.py").read_text() + "# edit\n")
    s1 = stamp()
    assert s1 != s0  # a callee of the native loop and of the monitors: every kernel compiles afresh
    (root / "plant" / "native_loop.py").write_text((root / "plant" / "native_loop.py").read_text() + "# edit\n")
    assert stamp() not in (s0, s1)
