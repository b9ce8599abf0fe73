"""The closed loop of a MuJoCo run, compiled: control updates without returning to Python.

:func:`loop_chunk` does, for control updates k0 ≤ k < k1, what the Python loop of
:func:`uuv_mujoco.closed_loop.run` does for each (and in the same order, so the two give the
same rows bit for bit: ``tests/test_native_loop.py``):

1. read qpos/qvel and convert them to x = [p, q, v, ω] (:func:`~.frames.paper_state_into`);
2. stop if x exploded (:func:`~.frames.exploded`), logging that state;
3. sample p_d, ṗ_d, p̈_d, p⃛_d at t_k (:func:`~uuv_mujoco.paper.trajectory.sample_kernel`);
4. add the sensor noise (drawn beforehand by the caller, from the scenario's seeded generator,
   in the order the Python loop draws it) and evaluate the law through its C function pointer
   (:mod:`uuv_mujoco.paper.native_abi`: its address checked beforehand, its buffer's length passed);
5. log the row every ``log_every`` updates, at the last and at a non-finite input (then stop);
6. keep the input peaks and the saturation counts;
7. check that MuJoCo's passive callback is still ours, write ``ctrl`` and call MuJoCo's own
   ``mj_step`` (through its C entry point) ``every`` times; stop if the passive callback saw a
   non-finite state or MuJoCo warned.

It runs with the GIL released (numba ``nogil``), so several runs on threads of one process step
in parallel. MuJoCo's warnings still reach the plant that caused them: the binding's warning
hook takes the GIL, and :meth:`MujocoPlant.run_native` is the Python frame calling MuJoCo.
A MuJoCo *error* (``mju_error``: its stack or arena exhausted) cannot be caught inside this
loop (the binding catches it with ``setjmp``/``longjmp`` around each of its calls; MuJoCo's own
handler, which this loop would reach, ends the process). So the loop is given only models whose
memory per step cannot change with the state and whose probe step through the binding fitted
in half of their memory (:meth:`~uuv_mujoco.plant.mujoco_plant.MujocoPlant.native_unsafe`); any
other runs in the Python loop, where the error becomes a failed run with MuJoCo's words.

Return codes (:data:`DONE` …): the chunk ran to k1 (or the run reached its final update), the
state exploded at update k, the input was not finite at k, the step from t_k faulted, or the
passive callback had been replaced before the step from t_k (nothing stepped).
"""

from __future__ import annotations

import ctypes
import sys

import numba as nb
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from .. import _numba_cache  # noqa: F401  (the package-wide cache stamp: before the first kernel)
from ..paper.layout import offsets
from ..paper.trajectory import sample_kernel
from . import mujoco_log
from .frames import exploded, paper_state_into

__all__ = ["loop_chunk", "plant_handles", "mj_step_address", "DONE", "EXPLODED", "NONFINITE_INPUT", "STEP_FAULT",
           "CALLBACK_REPLACED", "P_U1_MAX", "P_U1_MIN", "P_U2_MAX", "P_N", "P_SAT", "N_PEAKS",
           "S_N", "S_EVERY", "S_LOG_EVERY", "S_TRAJ_KIND", "S_LIMITED", "N_SPEC_I",
           "F_PERIOD", "F_DURATION", "F_LO", "F_HI", "F_NOISE", "N_SPEC_F",
           "A_STEP", "A_MODEL", "A_DATA", "A_LAW", "A_CB_WORD", "A_CB_OURS", "N_ADDR"]

DONE, EXPLODED, NONFINITE_INPUT, STEP_FAULT, CALLBACK_REPLACED = 0, 1, 2, 3, 4
# peaks: max |u1|, min u1, max |u2_i|, updates counted, saturation counts (4)
PEAK_FIELDS = (("U1_MAX", 1), ("U1_MIN", 1), ("U2_MAX", 1), ("N", 1), ("SAT", 4))
P_U1_MAX, P_U1_MIN, P_U2_MAX, P_N, P_SAT, N_PEAKS = offsets(PEAK_FIELDS)
# the loop's spec (uuv_mujoco.loop.LoopSpec.packed): integers: n, MuJoCo steps per update, log
# stride, the trajectory kernel's kind, limits on (1) or off (0) ...
SPEC_I_FIELDS = (("N", 1), ("EVERY", 1), ("LOG_EVERY", 1), ("TRAJ_KIND", 1), ("LIMITED", 1))
S_N, S_EVERY, S_LOG_EVERY, S_TRAJ_KIND, S_LIMITED, N_SPEC_I = offsets(SPEC_I_FIELDS)
# ... and floats: Δ (s), the duration (s), lo (4), hi (4) of (u1 N, u2 N m), σ of the noise (9: p, v, ω per axis)
SPEC_F_FIELDS = (("PERIOD", 1), ("DURATION", 1), ("LO", 4), ("HI", 4), ("NOISE", 9))
F_PERIOD, F_DURATION, F_LO, F_HI, F_NOISE, N_SPEC_F = offsets(SPEC_F_FIELDS)
# addresses (plant_handles): mj_step, mjModel*, mjData*, the law's C function, MuJoCo's
# mjcb_passive global (0: not readable from the loop) and the callback that must be in it
ADDR_FIELDS = (("STEP", 1), ("MODEL", 1), ("DATA", 1), ("LAW", 1), ("CB_WORD", 1), ("CB_OURS", 1))
A_STEP, A_MODEL, A_DATA, A_LAW, A_CB_WORD, A_CB_OURS, N_ADDR = offsets(ADDR_FIELDS)


@intrinsic
def _call_step(typingctx, fn, m, d):
    """``((void (*)(mjModel*, mjData*)) fn)(m, d)``: MuJoCo's ``mj_step`` by its address."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        vp = ir.IntType(8).as_pointer()
        f = builder.inttoptr(args[0], ir.FunctionType(ir.VoidType(), [vp, vp]).as_pointer())
        builder.call(f, [builder.inttoptr(args[1], vp), builder.inttoptr(args[2], vp)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _call_law(typingctx, fn, t, ref, x, buf, nbuf, u):
    """The law's C function (:data:`uuv_mujoco.paper.native_abi.LAW_SIGNATURE`) by its address;
    ``ref``, ``x``, ``buf``, ``u`` are addresses of float64 arrays, ``nbuf`` the buffer's length."""
    sig = types.void(types.int64, types.float64, types.int64, types.int64, types.int64, types.int64, types.int64)

    def codegen(context, builder, signature, args):
        dp = ir.DoubleType().as_pointer()
        i64 = ir.IntType(64)
        fnty = ir.FunctionType(ir.VoidType(), [ir.DoubleType(), dp, dp, dp, i64, dp])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        ptrs = [builder.inttoptr(a, dp) for a in (args[2], args[3], args[4], args[6])]
        builder.call(f, [args[1], ptrs[0], ptrs[1], ptrs[2], args[5], ptrs[3]])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _load_word(typingctx, addr):
    """The pointer-sized word at ``addr`` (MuJoCo's ``mjcb_passive``), as an int64."""
    sig = types.int64(addr)

    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        return builder.load(builder.inttoptr(args[0], i64.as_pointer()))

    return sig, codegen


def plant_handles(h: dict, law_fn: int) -> tuple[np.ndarray, tuple]:
    """(addresses ``A_*``, the plant's arrays (qpos, qvel, ctrl, actuator indices, warning
    counters, passive status)) for :func:`loop_chunk`, from
    :meth:`~uuv_mujoco.plant.mujoco_plant.MujocoPlant.native_handles` ``h`` and the law's address."""
    addr = np.zeros(N_ADDR, np.int64)
    addr[A_STEP], addr[A_MODEL], addr[A_DATA], addr[A_LAW] = h["step_fn"], h["m"], h["d"], law_fn
    addr[A_CB_WORD], addr[A_CB_OURS] = h["cb_addr"], h["cb_ours"]
    return addr, (h["qpos"], h["qvel"], h["ctrl"], h["act"], h["warnings"], h["pstatus"])


@nb.njit(nogil=True, cache=True)
def loop_chunk(addr, mj, law_buf, traj_prm, spec_i, spec_f, k0, k1, z, log, row):
    """Control updates k0 ≤ k < k1 of a run of n + 1 (module docstring); returns (code, k, row, bad).

    ``addr`` and ``mj`` are the plant's (:func:`plant_handles`), ``law_buf`` the law's buffer,
    ``traj_prm`` the trajectory kernel's parameters, ``spec_i``/``spec_f`` the loop's spec
    (``S_*``, ``F_*``: :meth:`uuv_mujoco.loop.LoopSpec.packed`). ``z`` (k1 − k0, 9) are the
    standard normals of those updates (or shape (0, 9) without noise), scaled by the spec's σ.
    Rows go to ``log`` = (t, x, u, pd, peaks) from ``row`` on; ``peaks`` (``P_*``) is updated.
    """
    step_fn, m, d, law_fn = addr[A_STEP], addr[A_MODEL], addr[A_DATA], addr[A_LAW]
    cb_addr, cb_ours = addr[A_CB_WORD], addr[A_CB_OURS]
    qpos, qvel, ctrl, act, warnings, pstatus = mj
    t, x, u, pd, peaks = log
    n, every, log_every, traj_kind = spec_i[S_N], spec_i[S_EVERY], spec_i[S_LOG_EVERY], spec_i[S_TRAJ_KIND]
    limited = spec_i[S_LIMITED] != 0
    period, duration = spec_f[F_PERIOD], spec_f[F_DURATION]
    lo = spec_f[F_LO:F_LO + 4]
    hi = spec_f[F_HI:F_HI + 4]
    noise = spec_f[F_NOISE:F_NOISE + 9]
    xk = np.zeros(13)
    xm = np.zeros(13)
    sample = np.zeros((4, 3))
    uk = np.zeros(4)
    noisy = z.shape[0] > 0
    sample_addr = sample.ctypes.data
    xk_addr = xk.ctypes.data
    xm_addr = xm.ctypes.data
    uk_addr = uk.ctypes.data
    buf_addr = law_buf.ctypes.data
    nbuf = law_buf.size
    for k in range(k0, k1):
        tk = k * period if k < n else duration
        paper_state_into(qpos, qvel, xk)
        bad = exploded(xk)
        if bad:
            sample_kernel(traj_kind, traj_prm, tk, sample)
            t[row] = tk
            x[row] = xk
            pd[row] = sample[0]
            return EXPLODED, k, row + 1, bad
        sample_kernel(traj_kind, traj_prm, tk, sample)
        if noisy:
            j = k - k0
            for i in range(13):
                xm[i] = xk[i]
            for i in range(3):
                xm[i] += noise[i] * z[j, i]
            for i in range(6):
                xm[7 + i] += noise[3 + i] * z[j, 3 + i]
            _call_law(law_fn, tk, sample_addr, xm_addr, buf_addr, nbuf, uk_addr)
        else:
            _call_law(law_fn, tk, sample_addr, xk_addr, buf_addr, nbuf, uk_addr)
        finite = np.isfinite(uk[0]) and np.isfinite(uk[1]) and np.isfinite(uk[2]) and np.isfinite(uk[3])
        if k % log_every == 0 or k == n or not finite:  # the final state is always logged
            t[row] = tk
            x[row] = xk
            pd[row] = sample[0]
            for i in range(4):
                u[row, i] = uk[i]
            row += 1
        if not finite:
            return NONFINITE_INPUT, k, row, 0
        # Peaks.add, in the same order
        peaks[P_N] += 1.0
        if limited:
            for i in range(4):
                if uk[i] < lo[i] or uk[i] > hi[i]:
                    peaks[P_SAT + i] += 1.0
        a = abs(uk[0])
        if a > peaks[P_U1_MAX]:
            peaks[P_U1_MAX] = a
        if uk[0] < peaks[P_U1_MIN]:
            peaks[P_U1_MIN] = uk[0]
        b = max(abs(uk[1]), abs(uk[2]), abs(uk[3]))
        if b > peaks[P_U2_MAX]:
            peaks[P_U2_MAX] = b
        if k == n:
            return DONE, k, row, 0
        if cb_addr != 0 and _load_word(cb_addr) != cb_ours:
            return CALLBACK_REPLACED, k, row, 0
        for i in range(4):
            ctrl[act[i]] = uk[i]
        before = 0
        for i in range(warnings.shape[0]):
            before += warnings[i]
        for _ in range(every):
            _call_step(step_fn, m, d)
        after = 0
        for i in range(warnings.shape[0]):
            after += warnings[i]
        if pstatus[1] != 0.0 or after != before:
            return STEP_FAULT, k, row, 0
    return DONE, k1, row, 0


_MJ_STEP = None


def mj_step_address() -> int:
    """The address of MuJoCo's C ``mj_step`` (the very library the binding uses)."""
    global _MJ_STEP
    if _MJ_STEP is None:
        for lib in mujoco_log.mujoco_libraries():
            try:
                _MJ_STEP = int(ctypes.cast(lib.mj_step, ctypes.c_void_p).value)
                break
            except AttributeError:
                continue
        else:
            raise RuntimeError("MuJoCo's C library (mj_step) was not found beside the binding "
                               f"({sys.modules['mujoco'].__file__})")
    return _MJ_STEP
