"""The discrete-time law's scalar solves, r⁺ and z⁺, compiled once (numba) for every caller.

:func:`~.fast.control_kernel` calls them inside the kernel and :class:`~.controller.Controller`
(the numpy law) from Python, so the two take the same root to the bit. The equations
(:mod:`.controller`'s docstring, "Discrete-time form"):

* r⁺: s = ‖r⁺‖ solves s (c0 + N/(ρ_m m(s) + ε)) = bn, m(s) = √(s² + σ) − √σ, c0 = 1/Δ + k_r:
  a quartic in m, solved in closed form (:func:`r_plus_closed_form`, Ferrari with the resolvent's
  largest root from :func:`cubic_largest_root`) and polished by Newton (:func:`r_plus_newton`);
* z⁺: (D + γ2(‖z⁺‖_m)) z⁺ = b, γ2(m) = ρ²/(ρ m + ε): an octic in m, solved by Newton from that
  closed form (:func:`z_plus_norm`).

The bisections (:func:`solve_r_plus_bisect`, :func:`solve_z_plus_bisect`, the solvers before the
closed form) are the fallback where a polish does not converge (never over the ranges of
``tests/test_closed_form_solves.py``, which also keeps an independent numpy bisection as a reference).
Divisions follow IEEE (numba's numpy error model): an overflow is an inf, and the fallback takes over.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .. import _numba_cache  # noqa: F401  (the package-wide cache stamp: before the first kernel)

__all__ = ["cubic_largest_root", "r_plus_closed_form", "r_plus_newton", "solve_r_plus", "solve_r_plus_bisect",
           "z_plus_norm", "solve_z_plus", "solve_z_plus_bisect"]

_BISECTIONS = 80
#: Newton steps allowed to polish the closed-form r⁺ (one is enough over tests/test_closed_form_solves.py's
#: ranges); a step below _NEWTON_DONE relative ends a polish or a Newton iteration: by quadratic
#: convergence the error left is then at rounding level
_POLISH_STEPS = 3
_NEWTON_DONE = 1e-8
_Z_ITERATIONS = 100
#: κ, ν, β inside which the closed form is used (and tested, with every power in range)
_BOX_LO, _BOX_HI = 1e-30, 1e30


@numba.njit(cache=True)
def solve_r_plus_bisect(bn, c0, N, rho_m, eps, sigma):
    """The reference: bisection on [0, bn/c0] (the solver before the closed form)."""
    sq = math.sqrt(sigma)
    lo, hi = 0.0, bn / c0
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if mid * (c0 + N / (rho_m * (math.sqrt(mid * mid + sigma) - sq) + eps)) < bn:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * hi:
            break
    return lo


@numba.njit(cache=True, error_model="numpy")
def cubic_largest_root(A, B, C):
    """The largest real root of y³ + A y² + B y + C: Cardano or Viète, then two Newton steps.

    Solved for y/S, S = max(|A|, √|B|, ∛|C|), so that no power of the coefficients overflows.
    """
    S = max(abs(A), math.sqrt(abs(B)), np.cbrt(abs(C)))
    if S == 0.0:
        return 0.0
    A = A / S
    B = B / S / S
    C = C / S / S / S
    a3 = A / 3.0
    p3 = (B - A * a3) / 3.0
    h = 0.5 * (C - a3 * B + 2.0 * a3 * a3 * a3)
    disc = h * h + p3 * p3 * p3
    if disc >= 0.0:  # one real root, t − a3 (Cardano), and −t/2 − a3 ± i(√3/2)(c − d)
        c = np.cbrt(-h - math.sqrt(disc)) if h >= 0.0 else np.cbrt(-h + math.sqrt(disc))
        d = -p3 / c if c != 0.0 else 0.0
        t = c + d
        re = -0.5 * t - a3
        im = 0.8660254037844386 * (c - d)
        others = re * re + im * im
    else:  # three real roots (Viète); t is the largest
        sp = math.sqrt(-p3)
        th = math.acos(min(1.0, max(-1.0, h / (p3 * sp)))) / 3.0 if p3 * sp != 0.0 else 0.0
        t = 2.0 * sp * math.cos(th)
        y1 = 2.0 * sp * math.cos(th - 2.0943951023931957) - a3  # the other two, at ∓2π/3
        others = y1 * (2.0 * sp * math.cos(th + 2.0943951023931957) - a3)
    y = t - a3
    if abs(t) + abs(a3) > 1e3 * abs(y) and others != 0.0:  # t − a3 cancels: from the product of the roots, −C
        y = -C / others
    for _ in range(2):
        dP = (3.0 * y + 2.0 * A) * y + B
        if dP != 0.0:
            y -= (((y + A) * y + B) * y + C) / dP
    return y * S


@numba.njit(cache=True, error_model="numpy")
def r_plus_closed_form(bn, c0, N, rho_m, eps, sigma):
    """The largest s ≥ 0 with s (c0 + N/(ρ_m m(s) + ε)) = bn, m(s) = √(s² + σ) − √σ: Ferrari.

    With q = √σ, κ = ρ_m q/ε, ν = N/(c0 ε), β = bn/(c0 q), B = 1 + ν and x = m/q, the equation
    is √(x(x+2)) (κx + B) = β (κx + 1), and its roots x ≥ 0 are those of the quartic
    x(x+2)(κx+B)² − β²(κx+1)². With y the largest real root of the resolvent
    y³ − 2β(1−κ) y² + (κ²β² + 2κB − B²) y + 2κ²βν and u = κβν/y, the quartic is
    [κx² + (κ+B−p)x + (B+u−r)] [κx² + (κ+B+p)x + (B+u+r)], r = √((B+u)² + β²),
    p = (κ(B+β²) + u(B+κ))/r. The first factor's constant is < 0: it holds exactly one positive
    root; the second holds the other two positive roots when there are three. Each difference
    that can cancel is formed another way (README, "The discrete-time law").
    """
    if bn == 0.0:
        return 0.0
    q = math.sqrt(sigma)
    k = rho_m * q / eps
    nu = N / (c0 * eps)
    be = bn / (c0 * q)
    if not (_BOX_LO <= k <= _BOX_HI and _BOX_LO <= nu <= _BOX_HI and _BOX_LO <= be <= _BOX_HI):
        # outside the box the formulas are not used; the gain N/ε (exact as κ, ν or β → 0) starts the
        # Newton polish, and the bisection takes over if that does not converge
        return bn / (c0 + N / eps)
    B = 1.0 + nu
    A = -2.0 * be * (1.0 - k)
    kb2 = k * k * be * be
    y = cubic_largest_root(A, kb2 + 2.0 * k * B - B * B, 2.0 * k * k * be * nu)
    if not (y != 0.0):
        return bn / (c0 + N / eps)  # not reached over the tested ranges; Newton and the fallback follow
    u = k * be * nu / y
    # B + u directly, or from the resolvent: B + u = (B² − κ²β² − y(y + A))/(2κ), whichever cancels less;
    # if both cancel (by more than 1e3), two Newton steps on the cubic that v = B + u solves:
    # 2κv³ + (κ²β² − 4κB − B²)v² + 2(B³ + κB² − κ²β² − κβ²ν)v + κ²β² + 2κβ²νB − B⁴
    Bu = B + u
    big = B + abs(u)
    t1 = B * B - kb2
    t2 = y * (y + A)
    if big * abs(t1 - t2) > (B * B + kb2 + abs(t2)) * abs(Bu):
        Bu = (t1 - t2) / (2.0 * k)
        big = (B * B + kb2 + abs(t2)) / (2.0 * k)
    if big > 1e3 * abs(Bu):
        kbn = k * be * be * nu
        c2 = kb2 - 4.0 * k * B - B * B
        c1 = 2.0 * (B * B * B + k * B * B - kb2 - kbn)
        c0v = kb2 + 2.0 * kbn * B - B * B * B * B
        for _ in range(2):
            dP = (6.0 * k * Bu + 2.0 * c2) * Bu + c1
            if dP != 0.0:
                Bu -= (((2.0 * k * Bu + c2) * Bu + c1) * Bu + c0v) / dP
    r = math.sqrt(Bu * Bu + be * be)
    # p r = κ(B + β²) + u(B + κ) = κβ² − B² + (B + u)(B + κ), whichever cancels less
    pr = k * (B + be * be) + u * (B + k)
    pr2 = k * be * be - B * B + Bu * (B + k)
    if (k * (B + be * be) + abs(u) * (B + k)) * abs(pr2) > (k * be * be + B * B + abs(Bu) * (B + k)) * abs(pr):
        pr = pr2
    p = pr / r
    # the factors' constants: their product is −β²
    if Bu >= 0.0:
        Cp = Bu + r
        Cm = -be * be / Cp
    else:
        Cm = Bu - r
        Cp = -be * be / Cm
    # the factors' x-coefficients κ + B ∓ p; the one that can cancel, directly or from their product
    # (κ + B)² − p² = B² + 2κB − κ²β² − 2κu, whichever cancels less
    prod = B * B + 2.0 * k * B - kb2 - 2.0 * k * u
    prod_big = B * B + 2.0 * k * B + kb2 + 2.0 * k * abs(u)
    Lm = k + B - p
    Lp = k + B + p
    if p <= 0.0:
        if (k + B - p) * abs(prod) > prod_big * abs(Lp):
            Lp = prod / Lm
    elif (k + B + p) * abs(prod) > prod_big * abs(Lm):
        Lm = prod / Lp
    sd = math.sqrt(Lm * Lm - 4.0 * k * Cm)
    x = -2.0 * Cm / (Lm + sd) if Lm >= 0.0 else (sd - Lm) / (2.0 * k)
    # three positive roots need the quartic's x² coefficient < 0 < its x coefficient (Descartes); then the
    # second factor holds two of them when Lp < 0: keep the largest
    if Lp < 0.0 and kb2 > B * B + 4.0 * k * B and k * be * be < B * B:
        d2 = Lp * Lp - 4.0 * k * Cp
        if d2 >= 0.0:
            x = max(x, (math.sqrt(d2) - Lp) / (2.0 * k))
    return q * math.sqrt(x * (x + 2.0))


@numba.njit(cache=True, error_model="numpy")
def r_plus_newton(bn, c0, N, rho_m, eps, sigma, s):
    """Polish s by Newton steps on s (c0 + N/(ρ_m m(s) + ε)) = bn; returns (s, steps taken), −1 if not converged."""
    q = math.sqrt(sigma)
    hi = bn / c0
    for i in range(_POLISH_STEPS):
        w = math.sqrt(s * s + sigma)
        Dn = rho_m * (s * s / (w + q)) + eps
        g = N / Dn
        dF = c0 + g - g * rho_m * s * s / (w * Dn)
        if not (dF > 0.0):
            return s, -1
        s_new = min(hi, max(0.0, s - (s * (c0 + g) - bn) / dF))
        if abs(s_new - s) <= _NEWTON_DONE * s_new:
            return s_new, i + 1
        s = s_new
    return s, -1


@numba.njit(cache=True, error_model="numpy")
def solve_r_plus(bn, c0, N, rho_m, eps, sigma):
    """s = ‖r⁺‖: the closed form polished by Newton; the bisection only if the polish did not converge."""
    s, steps = r_plus_newton(bn, c0, N, rho_m, eps, sigma, r_plus_closed_form(bn, c0, N, rho_m, eps, sigma))
    if steps < 0 or not (s >= 0.0):  # never over the tested ranges
        return solve_r_plus_bisect(bn, c0, N, rho_m, eps, sigma)
    return s


@numba.njit(cache=True)
def _z_excess(s, b, D, rho, eps, sigma):
    g = rho * rho / (rho * (math.sqrt(s * s + sigma) - math.sqrt(sigma)) + eps)
    acc = 0.0
    for i in range(3):
        x = b[i] / (D[i] + g)
        acc += x * x
    return math.sqrt(acc) - s


@numba.njit(cache=True)
def solve_z_plus_bisect(b, D, rho, eps, sigma, out):
    """The reference: bisection on [0, ‖b/D‖] (the solver before Newton)."""
    acc = 0.0
    for i in range(3):
        acc += (b[i] / D[i]) ** 2
    lo, hi = 0.0, math.sqrt(acc)
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        if _z_excess(mid, b, D, rho, eps, sigma) > 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * hi:
            break
    g = rho * rho / (rho * (math.sqrt(hi * hi + sigma) - math.sqrt(sigma)) + eps)
    for i in range(3):
        out[i] = b[i] / (D[i] + g)


@numba.njit(cache=True, error_model="numpy")
def z_plus_norm(b, D, rho, eps, sigma):
    """s = ‖z⁺‖ with s = ‖b/(D + γ2(s))‖ and the Newton iterations it took (an octic: no closed form).

    Start: the closed form of r⁺ with c0 = ‖b‖/‖b/D‖ (exact when the D_i are equal, and as γ2 → 0);
    then Newton on E(s) = s − ‖b/(D + γ2(s))‖, kept inside a bracket [lo, hi] with E(lo) < 0 < E(hi)
    (initially [0, ‖b/D‖]) by a bisection step whenever Newton would leave it.
    """
    bb = 0.0
    hh = 0.0
    for i in range(3):
        bb += b[i] * b[i]
        hh += (b[i] / D[i]) ** 2
    H = math.sqrt(hh)
    if bb == 0.0 or rho == 0.0 or H == 0.0:
        return H, 0
    nb = math.sqrt(bb)
    q = math.sqrt(sigma)
    rho2 = rho * rho
    s = min(H, r_plus_closed_form(nb, nb / H, rho2, rho, eps, sigma))
    if not (s >= 0.0):
        s = 0.5 * H
    lo, hi = 0.0, H
    for it in range(1, _Z_ITERATIONS + 1):
        w = math.sqrt(s * s + sigma)
        Dn = rho * (s * s / (w + q)) + eps
        g = rho2 / Dn
        a2 = 0.0
        a3 = 0.0
        for i in range(3):
            x = b[i] / (D[i] + g)
            a2 += x * x
            a3 += x * x / (D[i] + g)
        ps = math.sqrt(a2)
        E = s - ps
        if E == 0.0 or not (ps > 0.0):
            return s, it
        if E < 0.0:
            lo = s
        else:
            hi = s
        dE = 1.0 - g * (rho / Dn) * (s / w) * a3 / ps  # 1 − dψ/ds, dγ2/dm = −γ2²/ρ, dm/ds = s/w
        s_new = s - E / dE if dE > 0.0 else lo - 1.0
        if s_new > lo and s_new < hi:
            if abs(s_new - s) <= _NEWTON_DONE * s_new:
                return s_new, it
            s = s_new
        else:
            s = 0.5 * (lo + hi)
            if hi - lo <= 4e-16 * hi:
                return s, it
    return s, _Z_ITERATIONS


@numba.njit(cache=True, error_model="numpy")
def solve_z_plus(b, D, rho, eps, sigma, out):
    """z⁺ with (D + γ2(‖z⁺‖_m)) z⁺ = b: z⁺ = b/(D + γ2(s)), s from :func:`z_plus_norm` (the largest root)."""
    s, _ = z_plus_norm(b, D, rho, eps, sigma)
    g = rho * rho / (rho * (s * s / (math.sqrt(s * s + sigma) + math.sqrt(sigma))) + eps)
    if not (s >= 0.0 and g >= 0.0 and g < math.inf):  # an overflow; never over the tested ranges
        solve_z_plus_bisect(b, D, rho, eps, sigma, out)
        return
    for i in range(3):
        out[i] = b[i] / (D[i] + g)
