"""The controller of :mod:`.controller`, compiled: one numba kernel for eqs. (7)-(31).

:class:`FastController` takes the same arguments as :class:`~.controller.Controller` and gives
the same numbers (``tests/test_fast_controller.py`` compares every signal at random states, for
the continuous law and the discrete-time one, both bounding-function families). The numpy
:class:`~.controller.Controller` stays the readable reference; this module is the one the
closed loops run. Symbols and equation numbers are those of :mod:`.controller`.

Packed layouts (indices are module constants):

=========  =====================================================================
``cfg``    M (3), k_r, k_z, α, δ1, σ, ε1, ε2, Δ (0 for the continuous law),
           ρ1 family (0 published (51), 1 box) and its three constants, ρ2 family
           (0 published, 1 box) and C, J_predict (3)
``out``    e_p, e_v, r, ū1, z, r_fb, z_fb, u2 (3 each), u1, ρ1(‖v‖_s), ρ1(‖v‖_m),
           ρ1(‖v‖), ρ2, φa (3)
=========  =====================================================================
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .controller import (
    N_THETA2,
    ControlTerms,
    Controller,
    Rho1Box,
    Rho1Published,
    Rho2Box,
    Rho2Published,
)
from .. import _numba_cache  # noqa: F401  (the package-wide cache stamp: before the first kernel)
from .kinematics import cross, quat_rate, rotate, rotate_t, rotation_entries
from .layout import offsets
from .native_abi import LAW_SIGNATURE, at, signal_short_buffer
from .solvers import solve_r_plus as _solve_r_plus
from .solvers import solve_z_plus as _solve_z_plus
from ..vehicle.hydrodynamics import model5_accelerations

__all__ = ["PaperLaw", "FastController"]

#: cfg: C_<name> is each field's offset (:func:`~.layout.offsets`), N_CFG the length
CFG_FIELDS = (("M", 3), ("KR", 1), ("KZ", 1), ("ALPHA", 1), ("DELTA1", 1), ("SIGMA", 1), ("EPS1", 1), ("EPS2", 1),
              ("DT", 1), ("RHO1_KIND", 1), ("RHO1_P", 3), ("RHO2_KIND", 1), ("RHO2_C", 1), ("JPRED", 3))
(C_M, C_KR, C_KZ, C_ALPHA, C_DELTA1, C_SIGMA, C_EPS1, C_EPS2, C_DT, C_RHO1_KIND, C_RHO1_P, C_RHO2_KIND, C_RHO2_C,
 C_JPRED, N_CFG) = offsets(CFG_FIELDS)
#: out: O_<name>, N_OUT
OUT_FIELDS = (("EP", 3), ("EV", 3), ("R", 3), ("UBAR1", 3), ("Z", 3), ("RFB", 3), ("ZFB", 3), ("U2", 3), ("U1", 1),
              ("RHO1_S", 1), ("RHO1_M", 1), ("RHO1_V", 1), ("RHO2", 1), ("PHI_A", 3))
(O_EP, O_EV, O_R, O_UBAR1, O_Z, O_RFB, O_ZFB, O_U2, O_U1, O_RHO1_S, O_RHO1_M, O_RHO1_V, O_RHO2, O_PHI_A,
 N_OUT) = offsets(OUT_FIELDS)


@numba.njit(cache=True, inline="always")
def _rho1(kind, p0, p1, p2, x):
    """ρ1 and dρ1/dx: (51) for kind 0 (A, B), the box form for kind 1 (a, b, B)."""
    if kind == 0:
        val = math.sqrt(p0 * (x * x + x**4) + p1)
        return val, p0 * (2.0 * x + 4.0 * x**3) / (2.0 * val)
    s = p0 * x + p1 * x * x
    val = math.sqrt(s * s + p2)
    return val, s * (p0 + 2.0 * p1 * x) / val


# -- the kernel: no temporaries -----------------------------------------------------------------
# Every vector of the law is a 3-tuple of floats (registers once compiled), never an array: no
# allocation, no BLAS call. Each component is formed by the operations of the array expression it
# replaces, in the same order (the products Rᵀx, Lv̇ and Y2θ̂2 are summed left to right), and the
# scalar helpers below carry those expressions' text.


@numba.njit(cache=True, inline="always")
def _X_i(alpha, Mi, ev, a2, a1, Mi_ep, Yth, K, r_fb):
    """One component of the bracket X of (21)."""
    return -alpha * Mi * ev + a2 - alpha * (Mi - 1.0) * a1 - Mi_ep + Yth - K * r_fb


@numba.njit(cache=True, inline="always")
def _dX_i(alpha, Mi, dev, da2, da1, dep, slope_h, vdot, dK, r_fb, K, dfb):
    """One component of Ẋ, eq. (27)."""
    return -alpha * Mi * dev + da2 - alpha * (Mi - 1.0) * da1 - Mi * dep + slope_h * vdot - dK * r_fb - K * dfb


@numba.njit(cache=True, error_model="numpy")
def _dX(vdot, M, Mi, alpha, v, nvs, dep, da1, da2, slope_h, rho1_s, drho1_s, drho1_m, N, Dn, K,
        r_fb, fb_s, sq, beta, dt, c_dt):
    """d/dt of the bracket X of (21) for a given v̇ (affine in v̇; no ω̇ appears), eq. (27).

    Every vector argument, and the result, is a 3-tuple.
    """
    dev = (M[0] * vdot[0] - da1[0], M[1] * vdot[1] - da1[1], M[2] * vdot[2] - da1[2])
    dr = (dev[0] + alpha * dep[0], dev[1] + alpha * dep[1], dev[2] + alpha * dep[2])
    ds = (v[0] * vdot[0] + v[1] * vdot[1] + v[2] * vdot[2]) / nvs  # (25)
    dN = 2.0 * rho1_s * drho1_s * ds
    gam_v = dN / Dn - N * drho1_m * ds * (fb_s - sq) / (Dn * Dn)
    fb_q = r_fb[0] ** 2 + r_fb[1] ** 2 + r_fb[2] ** 2
    if dt == 0.0:
        dfb = dr
        dm = (r_fb[0] * dfb[0] + r_fb[1] * dfb[1] + r_fb[2] * dfb[2]) / fb_s
    else:
        db = (dr[0] / dt - Mi[0] * dep[0], dr[1] / dt - Mi[1] * dep[1], dr[2] / dt - Mi[2] * dep[2])
        dm = c_dt * (r_fb[0] * db[0] + r_fb[1] * db[1] + r_fb[2] * db[2] - fb_q * gam_v) / (fb_s - c_dt * fb_q * beta)
        g = gam_v - beta * dm
        dfb = (c_dt * (db[0] - g * r_fb[0]), c_dt * (db[1] - g * r_fb[1]), c_dt * (db[2] - g * r_fb[2]))
    dK = gam_v - beta * dm
    return (_dX_i(alpha, Mi[0], dev[0], da2[0], da1[0], dep[0], slope_h[0], vdot[0], dK, r_fb[0], K, dfb[0]),
            _dX_i(alpha, Mi[1], dev[1], da2[1], da1[1], dep[1], slope_h[1], vdot[1], dK, r_fb[1], K, dfb[1]),
            _dX_i(alpha, Mi[2], dev[2], da2[2], da1[2], dep[2], slope_h[2], vdot[2], dK, r_fb[2], K, dfb[2]))


@numba.njit(cache=True, inline="always")
def _phi_b_columns(phi_b, j, L0j, L1j, L2j, Mij, vj):
    """Columns 2j, 2j + 1 of φb = −L M⁻¹ Y1 (Y1's only entries in those columns: row j, v_j and |v_j| v_j)."""
    y_lin = vj
    y_quad = abs(vj) * vj
    phi_b[0, 2 * j] = -(L0j * Mij * y_lin)
    phi_b[1, 2 * j] = -(L1j * Mij * y_lin)
    phi_b[2, 2 * j] = -(L2j * Mij * y_lin)
    phi_b[0, 2 * j + 1] = -(L0j * Mij * y_quad)
    phi_b[1, 2 * j + 1] = -(L1j * Mij * y_quad)
    phi_b[2, 2 * j + 1] = -(L2j * Mij * y_quad)


@numba.njit(cache=True, inline="always")
def _row_dot(Y, i, th):
    """(Y θ)_i summed left to right."""
    acc = 0.0
    for j in range(Y.shape[1]):
        acc += Y[i, j] * th[j]
    return acc


@numba.njit(cache=True, inline="always", error_model="numpy")
def _dX_affine(M, Mi, alpha, v, nvs, dep, da1, da2, slope_h, rho1_s, drho1_s, drho1_m, N, Dn, K, r_fb, fb_s, sq,
               beta, dt, c_dt):
    """Ẋ = x0 + L v̇ of (27): x0 (:func:`_dX` at v̇ = 0) and the columns of L (from v̇ = e_j, less x0),
    returned as x0, L00, L10, L20, L01, L11, L21, L02, L12, L22."""
    x0 = _dX((0.0, 0.0, 0.0), M, Mi, alpha, v, nvs, dep, da1, da2, slope_h, rho1_s, drho1_s, drho1_m, N, Dn,
             K, r_fb, fb_s, sq, beta, dt, c_dt)
    c0 = _dX((1.0, 0.0, 0.0), M, Mi, alpha, v, nvs, dep, da1, da2, slope_h, rho1_s, drho1_s, drho1_m, N, Dn,
             K, r_fb, fb_s, sq, beta, dt, c_dt)
    c1 = _dX((0.0, 1.0, 0.0), M, Mi, alpha, v, nvs, dep, da1, da2, slope_h, rho1_s, drho1_s, drho1_m, N, Dn,
             K, r_fb, fb_s, sq, beta, dt, c_dt)
    c2 = _dX((0.0, 0.0, 1.0), M, Mi, alpha, v, nvs, dep, da1, da2, slope_h, rho1_s, drho1_s, drho1_m, N, Dn,
             K, r_fb, fb_s, sq, beta, dt, c_dt)
    return (x0, c0[0] - x0[0], c0[1] - x0[1], c0[2] - x0[2], c1[0] - x0[0], c1[1] - x0[1], c1[2] - x0[2],
            c2[0] - x0[0], c2[1] - x0[1], c2[2] - x0[2])


@numba.njit(cache=True, inline="always", error_model="numpy")
def _fill_Y2(Y2, w, phi_a, phi_b, d1):
    """Y2 of (28) (3, 23) at ω, with φa, φb of (27) in its ū̇1 columns."""
    w1, w2, w3 = w[0], w[1], w[2]
    for i in range(3):
        for j in range(N_THETA2):
            Y2[i, j] = 0.0
    Y2[1, 0] = -w3 * w1
    Y2[2, 0] = w1 * w2
    Y2[0, 1] = w2 * w3
    Y2[2, 1] = -w1 * w2
    Y2[0, 2] = -w2 * w3
    Y2[1, 2] = w3 * w1
    for i in range(3):
        Y2[i, 3 + 2 * i] = -w[i]
        Y2[i, 4 + 2 * i] = -abs(w[i]) * w[i]
    Y2[1, 9] = phi_a[2] / d1
    Y2[2, 16] = -phi_a[1] / d1
    for j in range(6):
        Y2[1, 10 + j] = phi_b[2, j] / d1
        Y2[2, 17 + j] = -phi_b[1, j] / d1


@numba.njit(cache=True, inline="always", error_model="numpy")
def _rho2(cfg, Y2, delta2):
    """ρ2 of (29): √C ‖Y2 𝟙‖ (the published family, kind 0) or Σ_j δ2_j ‖Y2 e_j‖ (the box, kind 1)."""
    if int(cfg[C_RHO2_KIND]) == 0:
        acc = 0.0
        for i in range(3):
            row = 0.0
            for j in range(N_THETA2):
                row += Y2[i, j]
            acc += row * row
        return math.sqrt(cfg[C_RHO2_C]) * math.sqrt(acc)
    rho2 = 0.0
    for j in range(N_THETA2):
        if delta2[j] != 0.0:
            rho2 += delta2[j] * math.sqrt(Y2[0, j] ** 2 + Y2[1, j] ** 2 + Y2[2, j] ** 2)
    return rho2


@numba.njit(cache=True, inline="always", error_model="numpy")
def _write_out(out, ep, ev, r, ubar1, z, r_fb, z_fb, u2, phi_a, u1, rho1_s, rho1_m, rho1_v, rho2):
    """The law's signals into ``out`` (layout OUT_FIELDS)."""
    for i in range(3):
        out[O_EP + i] = ep[i]
        out[O_EV + i] = ev[i]
        out[O_R + i] = r[i]
        out[O_UBAR1 + i] = ubar1[i]
        out[O_Z + i] = z[i]
        out[O_RFB + i] = r_fb[i]
        out[O_ZFB + i] = z_fb[i]
        out[O_U2 + i] = u2[i]
        out[O_PHI_A + i] = phi_a[i]
    out[O_U1] = u1
    out[O_RHO1_S] = rho1_s
    out[O_RHO1_M] = rho1_m
    out[O_RHO1_V] = rho1_v
    out[O_RHO2] = rho2


@numba.njit(cache=True, error_model="numpy")
def control_kernel(sample, p, q, v, w, cfg, th1, th2h, delta2, out, Y1, phi_b, Y2):
    """Eqs. (7)-(31) at one state; writes ``out``, Y1 (3, 6), φb (3, 6), Y2 (3, 23).

    ``sample`` is (4, 3): p_d, ṗ_d, p̈_d, p⃛_d (inertial). Allocates nothing (see above); the
    z⁺ solve's two vector arguments are staged in ``out``'s u2 and φa slots, written after it.
    Divisions follow IEEE (numba's numpy error model): a degenerate state gives inf or nan
    outputs, in the Python loop and the native one alike, never an exception.
    """
    M = (cfg[C_M], cfg[C_M + 1], cfg[C_M + 2])
    Mi = (1.0 / M[0], 1.0 / M[1], 1.0 / M[2])
    kr, kz, alpha, d1 = cfg[C_KR], cfg[C_KZ], cfg[C_ALPHA], cfg[C_DELTA1]
    sigma, eps1, eps2, dt = cfg[C_SIGMA], cfg[C_EPS1], cfg[C_EPS2], cfg[C_DT]
    sq = math.sqrt(sigma)
    vv = (v[0], v[1], v[2])
    ww = (w[0], w[1], w[2])
    R = rotation_entries(q[0], q[1], q[2], q[3])  # R(q) of (2)
    ep = rotate_t(R, p[0] - sample[0, 0], p[1] - sample[0, 1], p[2] - sample[0, 2])  # (7)
    a1 = rotate_t(R, sample[1, 0], sample[1, 1], sample[1, 2])
    a2 = rotate_t(R, sample[2, 0], sample[2, 1], sample[2, 2])
    a3 = rotate_t(R, sample[3, 0], sample[3, 1], sample[3, 2])
    ev = (M[0] * vv[0] - a1[0], M[1] * vv[1] - a1[1], M[2] * vv[2] - a1[2])  # (9)
    r = (ev[0] + alpha * ep[0] + d1, ev[1] + alpha * ep[1], ev[2] + alpha * ep[2])  # (11)
    for i in range(3):
        Y1[i, 2 * i] = v[i]
        Y1[i, 2 * i + 1] = abs(v[i]) * v[i]
    nvs = math.sqrt(vv[0] ** 2 + vv[1] ** 2 + vv[2] ** 2 + sigma)  # (22)
    nvm = nvs - sq
    nrs = math.sqrt(r[0] ** 2 + r[1] ** 2 + r[2] ** 2 + sigma)
    nrm = nrs - sq
    k1 = int(cfg[C_RHO1_KIND])
    P0, P1, P2 = cfg[C_RHO1_P], cfg[C_RHO1_P + 1], cfg[C_RHO1_P + 2]
    rho1_s, drho1_s = _rho1(k1, P0, P1, P2, nvs)
    rho1_m, drho1_m = _rho1(k1, P0, P1, P2, nvm)
    rho1_v, _ = _rho1(k1, P0, P1, P2, math.sqrt(vv[0] ** 2 + vv[1] ** 2 + vv[2] ** 2))
    N = rho1_s * rho1_s
    Mi_ep = (Mi[0] * ep[0], Mi[1] * ep[1], Mi[2] * ep[2])
    if dt == 0.0:
        r_fb = r
        Dn = rho1_m * nrm + eps1
    else:
        b = (r[0] / dt - Mi_ep[0], r[1] / dt - Mi_ep[1], r[2] / dt - Mi_ep[2])
        nb = math.sqrt(b[0] ** 2 + b[1] ** 2 + b[2] ** 2)
        s_plus = _solve_r_plus(nb, 1.0 / dt + kr, N, rho1_m, eps1, sigma)
        if nb > 0.0:
            f = s_plus / nb
            r_fb = (b[0] * f, b[1] * f, b[2] * f)
        else:
            r_fb = (0.0, 0.0, 0.0)
        # ‖r⁺‖_m as the solve uses it, without cancellation: s²/(√(s² + σ) + √σ)
        Dn = rho1_m * (s_plus * s_plus / (math.sqrt(s_plus * s_plus + sigma) + sq)) + eps1
    K = kr + N / Dn
    Yth = (th1[0] * vv[0] + th1[1] * abs(vv[0]) * vv[0], th1[2] * vv[1] + th1[3] * abs(vv[1]) * vv[1],
           th1[4] * vv[2] + th1[5] * abs(vv[2]) * vv[2])
    X = (_X_i(alpha, Mi[0], ev[0], a2[0], a1[0], Mi_ep[0], Yth[0], K, r_fb[0]),  # bracket of (21)
         _X_i(alpha, Mi[1], ev[1], a2[1], a1[1], Mi_ep[1], Yth[1], K, r_fb[1]),
         _X_i(alpha, Mi[2], ev[2], a2[2], a1[2], Mi_ep[2], Yth[2], K, r_fb[2]))
    ubar1 = (X[0], -X[2] / d1, X[1] / d1)  # B_μ⁻¹ X (17)
    u1 = ubar1[0] + ww[0]  # (18)
    z = (ww[0], ww[1] - ubar1[1], ww[2] - ubar1[2])  # (20)

    c = cross(ww, ep)
    dep = (-c[0] + vv[0] - a1[0], -c[1] + vv[1] - a1[1], -c[2] + vv[2] - a1[2])
    c = cross(ww, a1)
    da1 = (-c[0] + a2[0], -c[1] + a2[1], -c[2] + a2[2])
    c = cross(ww, a2)
    da2 = (-c[0] + a3[0], -c[1] + a3[1], -c[2] + a3[2])
    slope_h = (th1[0] + 2.0 * th1[1] * abs(vv[0]), th1[2] + 2.0 * th1[3] * abs(vv[1]),
               th1[4] + 2.0 * th1[5] * abs(vv[2]))
    fb_s = math.sqrt(r_fb[0] ** 2 + r_fb[1] ** 2 + r_fb[2] ** 2 + sigma)
    beta = N * rho1_m / (Dn * Dn)
    c_dt = 0.0 if dt == 0.0 else 1.0 / (1.0 / dt + K)
    # Ẋ = x0 + L v̇ (27)
    x0, L00, L10, L20, L01, L11, L21, L02, L12, L22 = _dX_affine(
        M, Mi, alpha, vv, nvs, dep, da1, da2, slope_h, rho1_s, drho1_s, drho1_m, N, Dn, K, r_fb, fb_s, sq, beta, dt,
        c_dt)
    # v̇ = a0 − M⁻¹Y1θ1, a0 = M⁻¹(−S(ω)Mv + B1u1), from (5)
    Mv = (M[0] * vv[0], M[1] * vv[1], M[2] * vv[2])
    c = cross(ww, Mv)
    a0 = (-c[0] * Mi[0] + u1 * Mi[0], -c[1] * Mi[1], -c[2] * Mi[2])
    phi_a = (x0[0] + (L00 * a0[0] + L01 * a0[1] + L02 * a0[2]),
             x0[1] + (L10 * a0[0] + L11 * a0[1] + L12 * a0[2]),
             x0[2] + (L20 * a0[0] + L21 * a0[1] + L22 * a0[2]))
    _phi_b_columns(phi_b, 0, L00, L10, L20, Mi[0], vv[0])
    _phi_b_columns(phi_b, 1, L01, L11, L21, Mi[1], vv[1])
    _phi_b_columns(phi_b, 2, L02, L12, L22, Mi[2], vv[2])
    _fill_Y2(Y2, w, phi_a, phi_b, d1)  # (28)
    rho2 = _rho2(cfg, Y2, delta2)  # (29)
    bmu_t_r = (r[0], -d1 * r[2], d1 * r[1])  # B_μᵀ r
    if dt == 0.0:
        z_fb = z
    else:
        Jh = (cfg[C_JPRED], cfg[C_JPRED + 1], cfg[C_JPRED + 2])
        zb = out[O_U2:O_U2 + 3]  # staging: b of the z⁺ solve (u2 is written below)
        zD = out[O_PHI_A:O_PHI_A + 3]  # staging: D (φa is written below)
        zb[0] = Jh[0] * z[0] / dt - bmu_t_r[0]
        zb[1] = Jh[1] * z[1] / dt - bmu_t_r[1]
        zb[2] = Jh[2] * z[2] / dt - bmu_t_r[2]
        zD[0] = Jh[0] / dt + kz
        zD[1] = Jh[1] / dt + kz
        zD[2] = Jh[2] / dt + kz
        _solve_z_plus(zb, zD, rho2, eps2, sigma, out[O_ZFB:O_ZFB + 3])
        z_fb = (out[O_ZFB], out[O_ZFB + 1], out[O_ZFB + 2])
    nzm = math.sqrt(z_fb[0] ** 2 + z_fb[1] ** 2 + z_fb[2] ** 2 + sigma) - sq
    gz = rho2 * rho2
    dz = rho2 * nzm + eps2
    c = cross(vv, Mv)
    u2 = (c[0] - _row_dot(Y2, 0, th2h) - kz * z_fb[0] - bmu_t_r[0] - gz * z_fb[0] / dz,  # (31)
          c[1] - _row_dot(Y2, 1, th2h) - kz * z_fb[1] - bmu_t_r[1] - gz * z_fb[1] / dz,
          c[2] - _row_dot(Y2, 2, th2h) - kz * z_fb[2] - bmu_t_r[2] - gz * z_fb[2] / dz)
    _write_out(out, ep, ev, r, ubar1, z, r_fb, z_fb, u2, phi_a, u1, rho1_s, rho1_m, rho1_v, rho2)


class PaperLaw(Controller):
    """The paper's law (7)-(31): :class:`~.controller.PaperLawReference` evaluated by
    :func:`control_kernel` (exported as ``uuv_mujoco.PaperLaw``; ``FastController`` and
    ``uuv_mujoco.PaperController`` are its former names, kept as aliases).

    ``evaluate(t, ref, p, q, v, w)`` (the controller protocol, :mod:`uuv_mujoco.control`; ``ref``
    the (4, 3) array p_d, ṗ_d, p̈_d, p⃛_d) is the allocation-free path the closed loops use: it
    fills ``self.out``, ``self.Y1``, ``self.phi_b``, ``self.Y2`` and returns (u1, u2 view). The
    law is time-invariant given ``ref``, so ``t`` is not used.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        G = self.gains
        cfg = np.zeros(N_CFG)
        cfg[C_M:C_M + 3] = self.M
        cfg[C_KR], cfg[C_KZ], cfg[C_ALPHA], cfg[C_DELTA1] = G.kr, G.kz, G.alpha, G.delta1
        cfg[C_SIGMA], cfg[C_EPS1], cfg[C_EPS2] = G.sigma, G.eps1, G.eps2
        cfg[C_DT] = 0.0 if self.dt is None else self.dt
        cfg[C_JPRED:C_JPRED + 3] = self.J_predict
        self.delta2 = np.zeros(N_THETA2)
        if isinstance(self.rho1, Rho1Published):
            cfg[C_RHO1_KIND] = 0
            cfg[C_RHO1_P:C_RHO1_P + 3] = (self.rho1.A, self.rho1.B, 0.0)
        elif isinstance(self.rho1, Rho1Box):
            cfg[C_RHO1_KIND] = 1
            cfg[C_RHO1_P:C_RHO1_P + 3] = (self.rho1.a, self.rho1.b, self.rho1.B)
        else:
            raise TypeError(f"FastController knows Rho1Published and Rho1Box, got {type(self.rho1).__name__}")
        if isinstance(self.rho2, Rho2Published):
            cfg[C_RHO2_KIND] = 0
            cfg[C_RHO2_C] = self.rho2.C
        elif isinstance(self.rho2, Rho2Box):
            cfg[C_RHO2_KIND] = 1
            self.delta2[:] = self.rho2.delta2
        else:
            raise TypeError(f"FastController knows Rho2Published and Rho2Box, got {type(self.rho2).__name__}")
        self.cfg = cfg
        self.out = np.zeros(N_OUT)
        self.Y1 = np.zeros((3, 6))
        self.phi_b = np.zeros((3, 6))
        self.Y2 = np.zeros((3, N_THETA2))
        self._sample = np.zeros((4, 3))

    def evaluate(self, t: float, ref: np.ndarray, p, q, v, w) -> tuple[float, np.ndarray]:
        control_kernel(ref, p, q, v, w, self.cfg, self.theta1_hat, self.theta2_hat, self.delta2,
                       self.out, self.Y1, self.phi_b, self.Y2)
        return float(self.out[O_U1]), self.out[O_U2:O_U2 + 3]

    def theorem1(self):
        """What Theorem 1's monitors need (:class:`~.theorem.Theorem1Law`): this law's
        parameters and the kernel's configuration of its continuous form (Δ = 0), read from
        this law, not built again."""
        from .theorem import Theorem1Law

        cfg = self.cfg.copy()
        cfg[C_DT] = 0.0
        return Theorem1Law(self.M, self.gains, self.theta1_hat, self.theta2_hat, self.rho1, self.rho2,
                           self.J_predict, self.trajectory, cfg, self.delta2)

    def native(self):
        """``(law, buffer, finish)`` of :mod:`.native_abi`: :func:`native_law` with this law's
        parameters; ``finish`` copies the last update's signals back to ``out``, ``Y1``, ``φb``, ``Y2``."""
        buf = np.zeros(N_BUF)
        buf[B_CFG:B_CFG + N_CFG] = self.cfg
        buf[B_TH1:B_TH1 + 6] = self.theta1_hat
        buf[B_TH2:B_TH2 + N_THETA2] = self.theta2_hat
        buf[B_DELTA2:B_DELTA2 + N_THETA2] = self.delta2
        return native_law, buf, self._native_finish

    def _native_finish(self, buf: np.ndarray) -> None:
        self.out[:] = buf[B_OUT:B_OUT + N_OUT]
        self.Y1[:] = buf[B_Y1:B_Y1 + 18].reshape(3, 6)
        self.phi_b[:] = buf[B_PHIB:B_PHIB + 18].reshape(3, 6)
        self.Y2[:] = buf[B_Y2:B_Y2 + 3 * N_THETA2].reshape(3, N_THETA2)

    def terms(self, t, p, q, v, w, sample=None) -> ControlTerms:
        traj = sample if sample is not None else self.trajectory(t)
        s = self._sample
        s[0], s[1], s[2], s[3] = traj.pd, traj.dpd, traj.ddpd, traj.dddpd
        f = np.asarray
        self.evaluate(t, s, f(p, float), f(q, float), f(v, float), f(w, float))
        o = self.out.copy()
        return ControlTerms(
            ep=o[O_EP:O_EP + 3], ev=o[O_EV:O_EV + 3], r=o[O_R:O_R + 3], ubar1=o[O_UBAR1:O_UBAR1 + 3],
            z=o[O_Z:O_Z + 3], Y1=self.Y1.copy(), phi_a=o[O_PHI_A:O_PHI_A + 3], phi_b=self.phi_b.copy(),
            Y2=self.Y2.copy(), rho1_s=float(o[O_RHO1_S]), rho1_m=float(o[O_RHO1_M]), rho1_v=float(o[O_RHO1_V]),
            rho2=float(o[O_RHO2]), u1=float(o[O_U1]), u2=o[O_U2:O_U2 + 3], r_fb=o[O_RFB:O_RFB + 3],
            z_fb=o[O_ZFB:O_ZFB + 3],
        )


#: the former name of :class:`PaperLaw` (deprecated: named after a technique, not the law)
FastController = PaperLaw


@numba.njit(cache=True)
def vector_field_kernel(x, u1, u2, M, J, h, g, out):
    """ẋ of (1), (4), (5) for x = [p, q, v, ω], as :func:`~.dynamics.vector_field`; writes ``out``."""
    q0, q1, q2, q3 = x[3], x[4], x[5], x[6]
    v0, v1, v2 = x[7], x[8], x[9]
    w0, w1, w2 = x[10], x[11], x[12]
    R = rotation_entries(q0, q1, q2, q3)
    out[0], out[1], out[2] = rotate(R, v0, v1, v2)  # ṗ = R v (4)
    out[3], out[4], out[5], out[6] = quat_rate(q0, q1, q2, q3, w0, w1, w2)  # (1)
    out[7], out[8], out[9], out[10], out[11], out[12] = model5_accelerations(
        M, J, h, g, R, v0, v1, v2, w0, w1, w2, u1, u2[0], u2[1], u2[2])  # (5)


# -- the law for the native closed loop (:mod:`.native_abi`) -----------------------------------
# buffer: cfg | θ̂1 (6) | θ̂2 (23) | δ2 (23) | out | Y1 (3×6) | φb (3×6) | Y2 (3×23)
BUF_FIELDS = (("CFG", N_CFG), ("TH1", 6), ("TH2", N_THETA2), ("DELTA2", N_THETA2), ("OUT", N_OUT), ("Y1", 18),
              ("PHIB", 18), ("Y2", 3 * N_THETA2))
B_CFG, B_TH1, B_TH2, B_DELTA2, B_OUT, B_Y1, B_PHIB, B_Y2, N_BUF = offsets(BUF_FIELDS)


@numba.cfunc(LAW_SIGNATURE, cache=True, nopython=True)
def native_law(t, ref, x, buf, n_buffer, u):
    """:func:`control_kernel` behind the C calling convention of :mod:`.native_abi`; a buffer of
    fewer than :data:`N_BUF` entries is left untouched and signalled (``signal_short_buffer``)."""
    if n_buffer < N_BUF:
        signal_short_buffer(numba.carray(u, (4,)), N_BUF)
        return
    r = numba.carray(ref, (4, 3))
    xs = numba.carray(x, (13,))
    out = numba.carray(at(buf, B_OUT), (N_OUT,))
    control_kernel(r, xs[0:3], xs[3:7], xs[7:10], xs[10:13], numba.carray(at(buf, B_CFG), (N_CFG,)),
                   numba.carray(at(buf, B_TH1), (6,)), numba.carray(at(buf, B_TH2), (N_THETA2,)),
                   numba.carray(at(buf, B_DELTA2), (N_THETA2,)), out, numba.carray(at(buf, B_Y1), (3, 6)),
                   numba.carray(at(buf, B_PHIB), (3, 6)), numba.carray(at(buf, B_Y2), (3, N_THETA2)))
    u[0] = out[O_U1]
    u[1] = out[O_U2]
    u[2] = out[O_U2 + 1]
    u[3] = out[O_U2 + 2]
