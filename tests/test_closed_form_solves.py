"""The discrete-time law's scalar solves: the closed-form r⁺ and the Newton z⁺ against bisection.

r⁺: s = ‖r⁺‖ solves s (c0 + N/(ρ m(s) + ε)) = b, m(s) = √(s² + σ) − √σ, on [0, b/c0];
z⁺: s = ‖z⁺‖ solves s = ‖b/(D + γ2(s))‖, γ2(s) = ρ²/(ρ m(s) + ε), on [0, ‖b/D‖]. Both take the
largest root where there are several (README, "The discrete-time law").

Two references, both bisections:

* the kept solvers (``solve_r_plus_bisect``, ``solve_z_plus_bisect`` of uuv_mujoco.paper.solvers,
  and their numpy text in tests/reference_solvers.py), the solvers before this change. Their own
  error is bounded, not rounding-level: 80 halvings
  resolve s only to (b/c0)·2⁻⁸⁰, and √(s² + σ) − √σ cancels for s ≪ √σ. They are compared
  to within 1e-12 relative plus that bound (first order, computed case by case);
* an exact one here: bisection on the float bit pattern (to the last bit), of the equation with
  m(s) = s²/(√(s² + σ) + √σ) (no cancellation), bracketing the largest root by a downward scan
  from the right end. The new solves agree with it to 1e-12 relative everywhere.

Parameters sweep σ, ε in [1e-12, 1e6], b in {0} ∪ [1e-12, 1e12], N in {0} ∪ [1e-12, 1e16],
ρ_m = ρ1(‖v‖_m) ≤ √N = ρ1(‖v‖_s) (ρ1 increasing), Δ in [1e-6, 1] (c0 = 1/Δ + k_r).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import reference_solvers as reference
from uuv_mujoco.paper import solvers

U = 2.0**-53  # unit roundoff
RTOL = 1e-12


# ---------------------------------------------------------------- exact references (bit bisection)


@numba.njit(cache=True)
def _m(s, sigma):
    return s * s / (math.sqrt(s * s + sigma) + math.sqrt(sigma))


@numba.njit(cache=True)
def _f_r(s, c0, N, rho, eps, sigma):
    """The r⁺ equation's left side, without cancellation."""
    return s * (c0 + N / (rho * _m(s, sigma) + eps))


@numba.njit(cache=True)
def _bits(x):
    return np.array([x]).view(np.int64)[0]


@numba.njit(cache=True)
def _float(i):
    return np.array([i]).view(np.float64)[0]


@numba.njit(cache=True)
def _largest_root_r(bn, c0, N, rho, eps, sigma):
    """The largest root of the r⁺ equation in [0, bn/c0], to the last bit."""
    H = bn / c0
    if bn == 0.0:
        return 0.0
    hi = H
    lo = H
    while lo > 0.0:  # down from H until the left side is below bn: the largest root is in [lo, hi]
        lo = lo * 0.999 if lo > 1e-300 else 0.0
        if _f_r(lo, c0, N, rho, eps, sigma) < bn:
            break
        hi = lo
    a, b = lo, hi
    while _bits(b) - _bits(a) > 1:
        mid = _float(_bits(a) + (_bits(b) - _bits(a)) // 2)
        if _f_r(mid, c0, N, rho, eps, sigma) < bn:
            a = mid
        else:
            b = mid
    return b if abs(_f_r(b, c0, N, rho, eps, sigma) - bn) <= abs(_f_r(a, c0, N, rho, eps, sigma) - bn) else a


@numba.njit(cache=True)
def _roots_r(bn, c0, N, rho, eps, sigma):
    """All sign changes of the r⁺ equation on a 0.1 % grid from bn/c0 down to bn/c0 · 1e-40."""
    H = bn / c0
    out = np.zeros(8)
    n = 0
    s = H
    prev = _f_r(s, c0, N, rho, eps, sigma) >= bn
    while s > H * 1e-40 and n < 8:
        t = s * 0.999
        cur = _f_r(t, c0, N, rho, eps, sigma) >= bn
        if cur != prev:
            out[n] = s
            n += 1
        prev = cur
        s = t
    return out[:n]


@numba.njit(cache=True)
def _norm3(x0, x1, x2):
    """‖(x0, x1, x2)‖ without underflow or overflow of the squares (b as small as 1e-150 is drawn)."""
    m = max(abs(x0), abs(x1), abs(x2))
    if m == 0.0:
        return 0.0
    return m * math.sqrt((x0 / m) ** 2 + (x1 / m) ** 2 + (x2 / m) ** 2)


@numba.njit(cache=True)
def _psi(s, b, D, rho, eps, sigma):
    g = rho * rho / (rho * _m(s, sigma) + eps)
    return _norm3(b[0] / (D[0] + g), b[1] / (D[1] + g), b[2] / (D[2] + g))


@numba.njit(cache=True)
def _largest_root_z(b, D, rho, eps, sigma):
    """The largest s in [0, ‖b/D‖] with s = ‖b/(D + γ2(s))‖, to the last bit."""
    H = _norm3(b[0] / D[0], b[1] / D[1], b[2] / D[2])
    if H == 0.0:
        return 0.0
    hi = H
    lo = H
    while lo > 0.0:
        lo = lo * 0.999 if lo > 1e-300 else 0.0
        if lo - _psi(lo, b, D, rho, eps, sigma) < 0.0:
            break
        hi = lo
    a, c = lo, hi
    while _bits(c) - _bits(a) > 1:
        mid = _float(_bits(a) + (_bits(c) - _bits(a)) // 2)
        if mid - _psi(mid, b, D, rho, eps, sigma) < 0.0:
            a = mid
        else:
            c = mid
    return c if abs(c - _psi(c, b, D, rho, eps, sigma)) <= abs(a - _psi(a, b, D, rho, eps, sigma)) else a


# ---------------------------------------------------------------- what the equations guarantee


def _scaled(bn, c0, N, rho, eps, sigma):
    q = math.sqrt(sigma)
    return rho * q / eps, N / (c0 * eps), bn / (c0 * q)


def _descartes_unique(k, nu, be):
    """The quartic's coefficients have one sign change (so one positive root) unless its x² coefficient
    is < 0 and its x coefficient > 0; that needs ν(κ − 1) > 1 + 3κ and β in a window."""
    B = 1.0 + nu
    return not (be * be * k * k > B * B + 4.0 * k * B and be * be * k < B * B)


def _old_r_error_bound(s, bn, c0, N, rho, eps, sigma):
    """First-order error of the kept bisection at the root s: resolution, stop, cancellation of m."""
    w = math.sqrt(s * s + sigma)
    Dn = rho * _m(s, sigma) + eps
    g = N / Dn
    dF = c0 + g - g * rho * s * s / (w * Dn)
    cancel = 4.0 * U * w * s * g * rho / Dn / max(dF, 1e-300)
    return (bn / c0) * 2.0**-80 + 2e-15 * s + cancel


def _check_r(bn, c0, N, rho, eps, sigma):
    """All the claims about one r⁺ solve; returns (new, old, exact)."""
    new = solvers.solve_r_plus(bn, c0, N, rho, eps, sigma)
    exact = _largest_root_r(bn, c0, N, rho, eps, sigma)
    old = solvers.solve_r_plus_bisect(bn, c0, N, rho, eps, sigma)
    old_np = reference.solve_r_plus_bisect(bn, c0, N, rho, eps, sigma)
    args = (bn, c0, N, rho, eps, sigma)
    assert abs(old - old_np) <= 1e-14 * old, (args, old, old_np)
    assert abs(new - exact) <= RTOL * exact, (args, new, exact)
    # the residual of the original equation: rounding level (one ulp of s times the slope)
    w = math.sqrt(new * new + sigma)
    Dn = rho * _m(new, sigma) + eps
    dF = c0 + N / Dn - N * rho * new * new / (w * Dn * Dn)
    assert abs(_f_r(new, c0, N, rho, eps, sigma) - bn) <= 8.0 * U * (bn + new * abs(dF)), args
    # against the kept bisection, within its own error, where the root is unique
    k, nu, be = _scaled(*args)
    if bn > 0.0 and _descartes_unique(k, nu, be):
        assert abs(new - old) <= RTOL * new + _old_r_error_bound(exact, *args), (args, new, old)
    return new, old, exact


def _draw_r(rng, n):
    sigma = 10 ** rng.uniform(-12, 6, n)
    eps = 10 ** rng.uniform(-12, 6, n)
    bn = 10 ** rng.uniform(-12, 12, n)
    N = 10 ** rng.uniform(-12, 16, n)
    dt = 10 ** rng.uniform(-6, 0, n)
    c0 = 1.0 / dt + 10 ** rng.uniform(-3, 3, n)
    rho = np.sqrt(N) * 10 ** rng.uniform(-6, 0, n)
    return bn, c0, N, rho, eps, sigma


# ---------------------------------------------------------------- r⁺


def _exp(lo, hi):
    return st.floats(lo, hi, allow_nan=False).map(lambda e: 10.0**e)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(bn=st.one_of(st.just(0.0), _exp(-12, 12)), dt=_exp(-6, 0), kr=_exp(-3, 3),
       N=st.one_of(st.just(0.0), _exp(-12, 16)), rho_frac=_exp(-6, 0), eps=_exp(-12, 6), sigma=_exp(-12, 6))
@example(bn=0.0, dt=0.01, kr=10.0, N=1e4, rho_frac=1.0, eps=1.0, sigma=0.01)  # b = 0
@example(bn=3.0, dt=0.01, kr=10.0, N=0.0, rho_frac=1.0, eps=1.0, sigma=0.01)  # N = 0: s = b/c0
@example(bn=1e12, dt=1e-6, kr=1e-3, N=1e16, rho_frac=1.0, eps=1e-12, sigma=1e-12)  # huge N/ε, σ tiny
@example(bn=1e-12, dt=1.0, kr=1e-3, N=1e16, rho_frac=1e-6, eps=1e-12, sigma=1e6)  # s ≪ √σ
@example(bn=1e12, dt=1.0, kr=1e-3, N=1e-12, rho_frac=1.0, eps=1e6, sigma=1e-12)  # N/ε tiny: s = b/c0
def test_r_plus_closed_form_matches_bisection(bn, dt, kr, N, rho_frac, eps, sigma):
    rho = math.sqrt(N) * rho_frac if N > 0.0 else rho_frac
    _check_r(bn, 1.0 / dt + kr, N, rho, eps, sigma)


def test_r_plus_random_sweep_and_the_root_it_picks():
    rng = np.random.default_rng(20240611)
    args = _draw_r(rng, 20000)
    multi = same = 0
    for a in zip(*args):
        new, old, exact = _check_r(*a)
        if not _descartes_unique(*_scaled(*a)):
            roots = _roots_r(*a)
            if len(roots) < 3:
                continue
            multi += 1
            # three roots s1 < s2 < s3: the new solve returns s3
            assert abs(new - roots[0]) <= 2e-3 * new, (a, new, roots)
            # the bisection converges to s1 or s3 (never to s2, where the left side falls);
            # it returns s3 whenever s3 ≥ 2 s2: its midpoints fall in (s3/2, s3) ⊂ (s2, s3)
            s3, s2 = roots[0], roots[1]
            agree = abs(old - new) <= RTOL * new + _old_r_error_bound(exact, *a)
            if s3 >= 2.0 * s2 * 1.002:
                assert agree, (a, old, new, roots)
            same += agree
    assert multi > 100  # the sweep does reach three roots
    assert same >= 0.95 * multi, (same, multi)


def _draw_scaled(rng, n):
    """κ = ρ_m √σ/ε, ν = N/(c0 ε), β = b/(c0 √σ) each log-uniform over the closed form's whole box,
    [1e-30, 1e30], independently (the sweep above reaches its corners only jointly), with √σ, ε, c0 varied."""
    k, nu, be = (10 ** rng.uniform(-30, 30, n) for _ in range(3))
    q, eps, c0 = 10 ** rng.uniform(-6, 3, n), 10 ** rng.uniform(-12, 6, n), 10 ** rng.uniform(0, 6, n)
    return be * c0 * q, c0, nu * c0 * eps, k * eps / q, eps, q * q


@pytest.mark.parametrize("draw", [_draw_r, _draw_scaled], ids=["physical", "scaled-box"])
def test_r_plus_closed_form_alone_and_its_newton_polish(draw):
    """Before the polish the closed form is already at 1e-12; one Newton step (two at most) ends it,
    and the bisection fallback is never taken."""
    rng = np.random.default_rng(7)
    steps = np.zeros(4, int)
    worst = 0.0
    for a in zip(*draw(rng, 20000)):
        exact = _largest_root_r(*a)
        s0 = solvers.r_plus_closed_form(*a)
        worst = max(worst, abs(s0 - exact) / exact)
        s, k = solvers.r_plus_newton(*a, s0)
        assert k in (1, 2), (a, k)
        assert abs(s - exact) <= RTOL * exact, (a, s, exact)
        steps[k] += 1
    assert worst < 1e-11, worst
    assert steps[1] >= 0.999 * steps.sum(), steps


def test_solves_are_total():
    """Far outside the tested ranges (every argument over ±300 decades) the solves still return,
    never raise, and stay in [0, b/c0] (r⁺) and within |b/D| (z⁺) wherever the bisection does."""
    rng = np.random.default_rng(11)
    out, out_old = np.zeros(3), np.zeros(3)
    with np.errstate(all="ignore"):
        for i in range(3000):
            a = tuple(10 ** rng.uniform(-300, 300, 6))
            hi = a[0] / a[1]
            for solve in (solvers.solve_r_plus, reference.solve_r_plus_bisect) if i < 500 else (solvers.solve_r_plus,):
                s = solve(*a)
                assert 0.0 <= s <= hi, (a, s)
            b, D = rng.normal(size=3) * 10 ** rng.uniform(-300, 300), 10 ** rng.uniform(-300, 300, 3)
            rho, eps, sigma = 10 ** rng.uniform(-300, 300, 3)
            solvers.solve_z_plus_bisect(b, D, rho, eps, sigma, out_old)
            lim = np.abs(b / D) * (1.0 + 1e-12)
            if np.all(np.abs(out_old) <= lim):
                solvers.solve_z_plus(b, D, rho, eps, sigma, out)
                assert np.all(np.abs(out) <= lim), (b, D, rho, eps, sigma, out)
                if i < 500:
                    assert np.all(np.abs(reference.solve_z_plus_bisect(b, D, rho, eps, sigma)) <= lim)


def test_r_plus_three_roots_at_a_test_state():
    """A state of tests/test_controller_identities.py's box_discrete controller: ρ_m √σ/ε = 273,
    N/(c0 ε) = 8.6e4, and three roots (8.0e-4, 0.116, 36.78); both solvers return the largest."""
    c0 = 1.0 / 0.01 + 10.0
    sigma, eps = 0.01, 1.0
    rho = 273.0 * eps / math.sqrt(sigma)
    N = 8.55e4 * c0 * eps
    bn = 682.0 * c0 * math.sqrt(sigma)
    roots = _roots_r(bn, c0, N, rho, eps, sigma)
    assert len(roots) == 3
    new, old, exact = _check_r(bn, c0, N, rho, eps, sigma)
    assert new == pytest.approx(roots[0], rel=2e-3) and old == pytest.approx(new, rel=1e-12)


def test_r_plus_edge_cases():
    c0 = 110.0
    assert reference.solve_r_plus_bisect(0.0, c0, 1e4, 100.0, 1.0, 0.01) == 0.0
    assert solvers.solve_r_plus(0.0, c0, 1e4, 100.0, 1.0, 0.01) == 0.0
    assert solvers.solve_r_plus(3.0, c0, 0.0, 1.0, 1.0, 0.01) == pytest.approx(3.0 / c0, rel=1e-15)
    # ρ_m = 0: the gain is N/ε at every s
    assert solvers.solve_r_plus(3.0, c0, 5.0, 0.0, 0.5, 0.01) == pytest.approx(3.0 / (c0 + 10.0), rel=1e-15)
    # N/(c0 ε) = 1e28: the root is ~ b/c0 · 1e-28; 80 halvings of [0, b/c0] cannot resolve it and the
    # kept bisection returns 0, the closed form the root
    a = (1.0, 1.0, 1e16, 1.0, 1e-12, 1e-12)
    assert solvers.solve_r_plus_bisect(*a) == 0.0
    new, _, exact = _check_r(*a)
    assert new > 0.0 and abs(new - exact) <= 1e-12 * exact


# ---------------------------------------------------------------- z⁺


def _z_draw(rng):
    sigma, eps = 10 ** rng.uniform(-12, 6), 10 ** rng.uniform(-12, 6)
    dt = 10 ** rng.uniform(-6, 0)
    D = 10 ** rng.uniform(-3, 3) * 10 ** rng.uniform(-1.5, 1.5, 3) / dt + 10 ** rng.uniform(-3, 3)
    b = rng.normal(size=3) * 10 ** rng.uniform(-12, 12)
    return b, D, 10 ** rng.uniform(-6, 8), eps, sigma


def _check_z(b, D, rho, eps, sigma):
    out_new, out_old = np.zeros(3), np.zeros(3)
    solvers.solve_z_plus(b, D, rho, eps, sigma, out_new)
    solvers.solve_z_plus_bisect(b, D, rho, eps, sigma, out_old)
    old_np = reference.solve_z_plus_bisect(b, D, rho, eps, sigma)
    s_exact = _largest_root_z(b, D, rho, eps, sigma)
    g = rho * rho / (rho * _m(s_exact, sigma) + eps)
    z_exact = b / (D + g)
    scale = max(float(np.max(np.abs(z_exact))), 1e-300)
    args = (b, D, rho, eps, sigma)
    assert np.max(np.abs(out_old - old_np)) <= 1e-13 * scale, args
    assert np.max(np.abs(out_new - z_exact)) <= RTOL * scale, (args, out_new, z_exact)
    s, its = solvers.z_plus_norm(b, D, rho, eps, sigma)
    # the residual of s = ‖b/(D + γ2(s))‖ at rounding level (one ulp of s times the slope); the
    # kernel takes norms by squaring, so below √(smallest normal) = 2⁻⁵¹¹ its s underflows to 0
    # (b ~ 1e-220 drawn by Hypothesis: z⁺ itself is still right, checked above)
    assert abs(s - _psi(s, b, D, rho, eps, sigma)) <= 8.0 * U * s * 2.0 + 2.0**-511, args
    # against the kept bisection, within its own error, where the root is unique: the scalar
    # equation with c0 = min D has a single root for every right side (then so has this one)
    q = math.sqrt(sigma)
    k, nu = rho * q / eps, rho * rho / (float(D.min()) * eps)
    if s_exact > 0.0 and nu * (k - 1.0) <= 1.0 + 3.0 * k:
        H = float(np.linalg.norm(b / D))
        w = math.sqrt(s_exact * s_exact + sigma)
        x = z_exact
        a3 = float(x @ (x / (D + g)))
        dpsi_dm = g * g / rho * a3 / s_exact if rho > 0.0 else 0.0
        dE = 1.0 - dpsi_dm * s_exact / w
        ds = H * 2.0**-80 + 2e-15 * s_exact + 4.0 * U * w * dpsi_dm / max(dE, 1e-300)
        # γ2 at the old solver's s, and its own cancellation
        dg = g * g / rho * (ds * s_exact / w + 4.0 * U * w) if rho > 0.0 else 0.0
        bound = dg / (float(D.min()) + g)
        assert np.max(np.abs(out_old - out_new)) <= (RTOL + 2.0 * bound) * scale, (args, out_old, out_new)
    return its


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(b=st.lists(st.floats(-1.0, 1.0, allow_nan=False), min_size=3, max_size=3), bscale=_exp(-12, 12),
       J=_exp(-3, 3), spread=st.lists(_exp(-1.5, 1.5), min_size=3, max_size=3), dt=_exp(-6, 0), kz=_exp(-3, 3),
       rho=st.one_of(st.just(0.0), _exp(-6, 8)), eps=_exp(-12, 6), sigma=_exp(-12, 6))
@example(b=[0.0, 0.0, 0.0], bscale=1.0, J=0.3, spread=[1.0, 1.0, 1.0], dt=0.01, kz=10.0, rho=5.0, eps=1.0,
         sigma=0.01)  # b = 0
@example(b=[0.3, -0.2, 0.1], bscale=1.0, J=0.3, spread=[1.0, 1.0, 1.0], dt=0.01, kz=10.0, rho=0.0, eps=1.0,
         sigma=0.01)  # ρ2 = 0: z⁺ = b/D
@example(b=[0.3, -0.2, 0.1], bscale=1e12, J=1e3, spread=[0.1, 1.0, 10.0], dt=1e-6, kz=1e-3, rho=1e8, eps=1e-12,
         sigma=1e-12)  # huge ρ²/ε, σ tiny
def test_z_plus_newton_matches_bisection(b, bscale, J, spread, dt, kz, rho, eps, sigma):
    b = np.array(b) * bscale
    D = J * np.array(spread) / dt + kz
    _check_z(b, D, rho, eps, sigma)


def test_z_plus_random_sweep_and_its_iterations():
    rng = np.random.default_rng(31)
    its = np.array([_check_z(*_z_draw(rng)) for _ in range(10000)])
    assert its.max() <= solvers._Z_ITERATIONS - 1  # always converged, not stopped by the cap
    assert np.mean(its) < 2.5 and np.percentile(its, 99) <= 6, (np.mean(its), np.percentile(its, 99))


def test_z_plus_equal_inertias_is_the_r_plus_equation():
    """With D1 = D2 = D3 the z⁺ equation is the r⁺ one (c0 = D, N = ρ², ρ_m = ρ): the start is the root."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        b, D, rho, eps, sigma = _z_draw(rng)
        D = np.full(3, D[0])
        s, its = solvers.z_plus_norm(b, D, rho, eps, sigma)
        s_r = solvers.solve_r_plus(float(np.linalg.norm(b)), D[0], rho * rho, rho, eps, sigma)
        assert abs(s - s_r) <= 1e-12 * s_r and its <= 2, (b, D, rho, eps, sigma, s, s_r, its)
