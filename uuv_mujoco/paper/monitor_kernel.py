"""Theorem 1's monitors over every logged row in one compiled pass.

For each row k of a run (time t_k, state x_k = [p, q, v, ω]) the kernel samples p_d and its
derivatives (:func:`~.trajectory.sample_kernel`), evaluates the continuous law (7)-(31) with
:func:`~.fast.control_kernel`, and reduces what it wrote to the per-row monitors, keeping
only the (3, 6) Y1 and (3, 23) Y2 of the row in hand (no stack of them over the rows). The
arithmetic is written out in the order numpy uses in :func:`~.theorem.lyapunov_V`,
:func:`~.theorem.mismatch_margins` and :func:`~.kinematics.to_body`, so that the monitors agree
with the row-by-row path (``uuv_mujoco.monitors.monitors_reference``) bit for bit wherever numpy's own
arithmetic is a plain left-to-right loop (``tests/test_monitor_kernel.py`` says where not).

==========  ===========================  ====  =====================================================
symbol      code name                    unit  meaning
==========  ===========================  ====  =====================================================
V           ``V``                        —     ½rᵀr + ½zᵀJz + ½e_pᵀe_p, eq. (35), true J
θ̃1          ``th1_tilde``                —     θ̂1 − θ1, eq. (14)
θ̃2          ``th2_tilde``                —     θ2 − θ̂2, eq. (29)
ρ1(‖v‖)     ``out[O_RHO1_V]``            N     bounding function of (14) at ‖v‖ itself
ρ2          ``out[O_RHO2]``              N m   bounding function of (29)
η0          ``eta0``                     m/s   the constant of (40) (:func:`~.theorem.theorem1_constants`)
M⁻¹         ``Mi``                       1/kg  the true vehicle's, as in (40)
δ           (δ1, 0, 0)                   m/s   the offset of (11)
Rᵀṗ_d       ``b``                        m/s   ṗ_d in the body frame, R of (2)
==========  ===========================  ====  =====================================================

Per row the kernel writes

==================  ==========================================  =============
array               value                                       source
==================  ==========================================  =============
``V``               V(t_k)                                      (35)
``margin_rho1``     ρ1(‖v‖) − ‖Y1θ̃1‖                            (14)
``margin_rho2``     ρ2 − ‖Y2θ̃2‖                                 (29)
``margin_eq40``     η0 − ‖−M⁻¹δ + (M⁻¹ − I)Rᵀṗ_d‖               (40)
==================  ==========================================  =============

and the whole ``out`` of :mod:`.fast` at the first row (the law's demand at the initial state).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .. import _numba_cache  # noqa: F401  (the package-wide cache stamp: before the first kernel)
from .fast import N_OUT, O_EP, O_R, O_RHO1_V, O_RHO2, O_Z, control_kernel
from .kinematics import body_from_inertial
from .trajectory import sample_kernel

__all__ = ["monitor_rows", "monitor_rows_sampled"]


@numba.njit(cache=True, nogil=True, inline="always")
def _norm3(a0, a1, a2):
    """‖a‖ summed as ``np.linalg.norm(·, axis=-1)`` sums three squares: (a0² + a1²) + a2²."""
    return math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)


@numba.njit(cache=True, nogil=True, inline="always")
def _dot(Y, i, th):
    """(Y θ)_i summed left to right."""
    acc = 0.0
    for j in range(Y.shape[1]):
        acc += Y[i, j] * th[j]
    return acc


@numba.njit(cache=True, nogil=True, inline="always")
def _row(k, sample, xk, cfg, th1_hat, th2_hat, delta2, J, Mi, delta1, eta0, th1_tilde, th2_tilde,
         out, Y1, phi_b, Y2, V, margin_rho1, margin_rho2, margin_eq40):
    """The monitors of row k from its sample p_d, ṗ_d, p̈_d, p⃛_d (4, 3) and its state [p, q, v, ω]."""
    control_kernel(sample, xk[0:3], xk[3:7], xk[7:10], xk[10:13], cfg, th1_hat, th2_hat, delta2,
                   out, Y1, phi_b, Y2)
    # V of (35): ½ Σ r_i² + ½ Σ z_i (J_i z_i) + ½ Σ e_p,i², each sum left to right
    sr = out[O_R] * out[O_R] + out[O_R + 1] * out[O_R + 1] + out[O_R + 2] * out[O_R + 2]
    sz = (out[O_Z] * (J[0] * out[O_Z]) + out[O_Z + 1] * (J[1] * out[O_Z + 1])
          + out[O_Z + 2] * (J[2] * out[O_Z + 2]))
    se = out[O_EP] * out[O_EP] + out[O_EP + 1] * out[O_EP + 1] + out[O_EP + 2] * out[O_EP + 2]
    V[k] = 0.5 * sr + 0.5 * sz + 0.5 * se
    # (14): ρ1(‖v‖) − ‖Y1 θ̃1‖
    margin_rho1[k] = out[O_RHO1_V] - _norm3(_dot(Y1, 0, th1_tilde), _dot(Y1, 1, th1_tilde), _dot(Y1, 2, th1_tilde))
    # (29): ρ2 − ‖Y2 θ̃2‖
    margin_rho2[k] = out[O_RHO2] - _norm3(_dot(Y2, 0, th2_tilde), _dot(Y2, 1, th2_tilde), _dot(Y2, 2, th2_tilde))
    # (40): Rᵀṗ_d = d − 2q0 (q_v × d) + 2 q_v × (q_v × d), as kinematics.to_body forms it
    b0, b1, b2 = body_from_inertial(xk[3], xk[4], xk[5], xk[6], sample[1, 0], sample[1, 1], sample[1, 2])
    # −M⁻¹δ + (M⁻¹ − I)Rᵀṗ_d with δ = (δ1, 0, 0)
    w0 = -Mi[0] * delta1 + (Mi[0] - 1.0) * b0
    w1 = -Mi[1] * 0.0 + (Mi[1] - 1.0) * b1
    w2 = -Mi[2] * 0.0 + (Mi[2] - 1.0) * b2
    margin_eq40[k] = eta0 - _norm3(w0, w1, w2)


@numba.njit(cache=True, nogil=True)
def monitor_rows(kind, prm, t, x, cfg, th1_hat, th2_hat, delta2, J, Mi, delta1, eta0, th1_tilde, th2_tilde,
                 V, margin_rho1, margin_rho2, margin_eq40, out0):
    """Theorem 1's per-row monitors (table above) for rows t (n,), x (n, 13), p_d from a packed trajectory.

    ``kind, prm`` are the trajectory's ``native()``; ``cfg, th1_hat, th2_hat, delta2`` the
    continuous law's packed form (:class:`~.fast.FastController` with ``dt=None``); ``J``, ``Mi``
    = 1/M, θ̃1, θ̃2 the true vehicle's; ``delta1`` = δ1 and ``eta0`` = η0 of (40). Writes
    ``V``, the three margins (n,) and ``out0`` (``out`` of :mod:`.fast` at row 0, if any).
    """
    n = t.shape[0]
    sample = np.zeros((4, 3))
    out = np.zeros(N_OUT)
    Y1 = np.zeros((3, 6))
    phi_b = np.zeros((3, 6))
    Y2 = np.zeros((3, th2_hat.shape[0]))
    for k in range(n):
        sample_kernel(kind, prm, t[k], sample)
        _row(k, sample, x[k], cfg, th1_hat, th2_hat, delta2, J, Mi, delta1, eta0, th1_tilde, th2_tilde,
             out, Y1, phi_b, Y2, V, margin_rho1, margin_rho2, margin_eq40)
        if k == 0:
            out0[:] = out


@numba.njit(cache=True, nogil=True)
def monitor_rows_sampled(samples, x, cfg, th1_hat, th2_hat, delta2, J, Mi, delta1, eta0, th1_tilde, th2_tilde,
                         V, margin_rho1, margin_rho2, margin_eq40, out0):
    """:func:`monitor_rows` with p_d, ṗ_d, p̈_d, p⃛_d given per row, ``samples`` (n, 4, 3), for a
    trajectory that has no packed form."""
    n = x.shape[0]
    out = np.zeros(N_OUT)
    Y1 = np.zeros((3, 6))
    phi_b = np.zeros((3, 6))
    Y2 = np.zeros((3, th2_hat.shape[0]))
    for k in range(n):
        _row(k, samples[k], x[k], cfg, th1_hat, th2_hat, delta2, J, Mi, delta1, eta0, th1_tilde, th2_tilde,
             out, Y1, phi_b, Y2, V, margin_rho1, margin_rho2, margin_eq40)
        if k == 0:
            out0[:] = out
