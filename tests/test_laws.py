"""The other laws of ``uuv_mujoco.laws``: the nominal law (the paper's with ρ1 = ρ2 = 0) and the
geometric law after Lee, Leok & McClamroch, each against its own mathematics and on ``default``.

Two tests here assert that a law says it carries no theorem (``obj.theorem1()`` is None) and is
then not reported as the paper's (``is_paper_law(obj)`` is False,
``test_nominal_is_not_reported_as_the_paper_law``; see :mod:`uuv_mujoco.laws.registry`).
"""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import uuv_mujoco as um
from uuv_mujoco.control import ControllerProtocol, controller_name, is_paper_law
from uuv_mujoco.laws.geometric import (
    GeometricController,
    attitude_errors,
    desired_attitude,
    make_geometric,
)
from uuv_mujoco.laws.nominal import RHO1_FLOOR, NominalController, make_nominal, nominal
from uuv_mujoco.paper.controller import N_THETA2, ControlTerms, Controller, Rho2Box, theta2
from uuv_mujoco.paper.dynamics import vector_field
from uuv_mujoco.paper.kinematics import quat_from_rotvec, rotation, skew
from uuv_mujoco.paper.trajectory import SoftStart
from uuv_mujoco.paper.vehicle import VehicleParams

VEH = um.load_vehicle("bluerov2_heavy")
SC = um.load_scenario("default")
TH1 = VEH.theta1
TH2 = theta2(VEH.J, VEH.g, TH1)
rng = np.random.default_rng(2010)


def _states(n, seed):
    r = np.random.default_rng(seed)
    return [(r.uniform(0.5, 40.0), np.concatenate([r.uniform(-3, 8, 3), quat_from_rotvec(r.normal(size=3)),
                                                    r.normal(0, 0.6, 3), r.normal(0, 0.4, 3)])) for _ in range(n)]


STATES = _states(8, 7)


def _sample(traj, t):
    s = traj(t)
    return np.array([s.pd, s.dpd, s.ddpd, s.dddpd])


# ---------------------------------------------------------------------------------------------
# the nominal law
# ---------------------------------------------------------------------------------------------

class _Rho1Zero:
    """ρ1 ≡ 0 for the numpy reference law (which takes any object with value_and_slope)."""

    def value_and_slope(self, x):
        return 0.0, 0.0


def _nominal_pair(form):
    robust = SC.controller(VEH, form=form)
    nom = nominal(robust)
    ref = Controller(robust.M, robust.gains, robust.theta1_hat, robust.theta2_hat, _Rho1Zero(),
                     Rho2Box((0.0,) * N_THETA2), robust.trajectory, dt=robust.dt, J_predict=robust.J_predict)
    return robust, nom, ref


@pytest.mark.parametrize("form", ["discrete", "continuous"])
def test_nominal_keeps_the_paper_laws_gains_estimates_form_and_J_predict(form):
    robust, nom, _ = _nominal_pair(form)
    assert isinstance(nom, NominalController) and isinstance(nom, ControllerProtocol)
    assert nom.gains == robust.gains and nom.dt == robust.dt and nom.trajectory is robust.trajectory
    for name in ("M", "theta1_hat", "theta2_hat", "J_predict"):
        np.testing.assert_array_equal(getattr(nom, name), getattr(robust, name))
    assert nom.theorem1() is None
    assert "nominal" in nom.name and ("continuous" in nom.name) == (form == "continuous")


@pytest.mark.parametrize("form", ["discrete", "continuous"])
@pytest.mark.parametrize("k", range(len(STATES)))
def test_nominal_robust_terms_are_exactly_zero(form, k):
    """γ1 r_fb and γ2 z_fb, computed as (21) and (31) define them from the kernel's own signals,
    add exactly nothing: k_r + γ1 == k_r (and 1/Δ + k_r + γ1 == 1/Δ + k_r) in floating point,
    and ρ2 == 0.0 so γ2 z_fb == 0."""
    _, nom, _ = _nominal_pair(form)
    t, x = STATES[k]
    s = nom.terms(t, x[0:3], x[3:7], x[7:10], x[10:13])
    G = nom.gains
    assert s.rho1_s == s.rho1_m == s.rho1_v == math.sqrt(RHO1_FLOOR) == 2.0 ** -537
    assert s.rho2 == 0.0
    nfb = math.sqrt(s.r_fb @ s.r_fb + G.sigma) - math.sqrt(G.sigma)
    gamma1 = s.rho1_s**2 / (s.rho1_m * nfb + G.eps1)
    assert G.kr + gamma1 == G.kr
    if nom.dt is not None:
        assert (1.0 / nom.dt + G.kr) + gamma1 == 1.0 / nom.dt + G.kr
    gamma2 = s.rho2**2 / (s.rho2 * 1.0 + G.eps2)
    assert np.all(gamma2 * s.z_fb == 0.0)


@pytest.mark.parametrize("form", ["discrete", "continuous"])
def test_nominal_law_does_not_depend_on_eps_bit_for_bit(form):
    """ε1, ε2 enter (21), (31) only through the robust terms: changing them by six orders of
    magnitude changes no signal in a single bit."""
    _, nom, _ = _nominal_pair(form)
    others = [NominalController(nom.M, dataclasses.replace(nom.gains, eps1=e, eps2=e), nom.theta1_hat,
                                nom.theta2_hat, nom.trajectory, dt=nom.dt, J_predict=nom.J_predict)
              for e in (1e-3, 1e3)]
    for t, x in STATES:
        a = nom.terms(t, x[0:3], x[3:7], x[7:10], x[10:13])
        for other in others:
            b = other.terms(t, x[0:3], x[3:7], x[7:10], x[10:13])
            for f in ("ubar1", "u2", "z", "r_fb", "z_fb", "phi_a", "phi_b", "Y2"):
                assert np.array_equal(getattr(a, f), getattr(b, f)), f
            assert a.u1 == b.u1


@pytest.mark.parametrize("form", ["discrete", "continuous"])
@pytest.mark.parametrize("k", range(len(STATES)))
def test_nominal_law_equals_the_numpy_reference_with_exact_zero_bounds(form, k):
    """The kernel with ρ1 = √2⁻¹⁰⁷⁴ against the numpy law (7)-(31) with ρ1 ≡ 0, ρ2 ≡ 0: the same
    agreement as ``tests/test_fast_controller.py`` (a few ulp of each signal's largest entry)."""
    _, nom, ref = _nominal_pair(form)
    t, x = STATES[k]
    args = (t, x[0:3], x[3:7], x[7:10], x[10:13])
    a, b = ref.terms(*args), nom.terms(*args)
    for f in (f.name for f in dataclasses.fields(ControlTerms)):
        if f.startswith("rho1"):
            continue  # 0 against 2⁻⁵³⁷: the documented difference
        va, vb = np.asarray(getattr(a, f), float), np.asarray(getattr(b, f), float)
        scale = max(float(np.max(np.abs(va))), 1e-300)
        assert float(np.max(np.abs(va - vb))) <= 1e-11 * scale, f


def test_nominal_refuses_what_is_not_the_paper_law():
    with pytest.raises(TypeError, match="paper's law"):
        nominal(make_geometric(VEH, SC))


def test_nominal_on_default_completes_and_its_robust_terms_are_zero_along_the_run():
    """60 s of ``default`` on MuJoCo: completes, ends δ1/α = 1 cm from p_d (the law's offset), and
    flies bit for bit the same trajectory with ε1 = ε2 = 1000: the robust terms did nothing."""
    nom = make_nominal(VEH, SC)
    res = um.run(SC, controller=nom)
    assert res.completed, res.message
    e = res.position_error
    delta_over_alpha = SC.gains.delta1 / SC.gains.alpha
    assert abs(e[-1] - delta_over_alpha) < 2e-4, e[-1]  # measured 0.009987 m
    assert e.max() < 0.35  # measured 0.322 m
    res2 = um.run(SC, controller=make_nominal(VEH, SC, eps1=1000.0, eps2=1000.0))
    assert np.array_equal(res.x, res2.x) and np.array_equal(res.u2, res2.u2)
    assert res.summary()["peak_u2_Nm"] < 3.0  # measured 2.66 N m


def test_nominal_is_not_reported_as_the_paper_law():
    """The nominal law says it carries no theorem (``theorem1()`` is None): Theorem 1 needs the
    robust terms under (14), (29)."""
    nom = make_nominal(VEH, SC)
    assert is_paper_law(nom) is False
    assert "nominal" in controller_name(nom)
    s = um.run(SC.replace(duration=1.0), controller=nom).summary()
    assert s["theorem1"].startswith("not applicable") and s["bound_holds"] is None


def _python_scenario(tmp_path, obj, params=""):
    text = f"""
name = "laws"
duration = 2.0
[controller]
kind = "python"
object = "{obj}"
{params}
[trajectory]
kind = "soft_start"
amplitude = [5.0, 5.0, 2.0]
k = 0.002
tau = [0.0, 10.0, 20.0]
"""
    path = tmp_path / "laws.toml"
    path.write_text(text)
    return um.load_scenario(path)


def test_make_nominal_from_a_python_controller_scenario(tmp_path):
    """No [estimates]/[bounds] there: default's gains, form and bounds, θ̂ = 0.8 θ unless given."""
    sc = _python_scenario(tmp_path, "uuv_mujoco.laws.nominal:make_nominal")
    assert sc.estimate_fraction is None
    nom = sc.make_controller(VEH)
    assert isinstance(nom, NominalController)
    assert nom.gains == SC.gains and nom.dt == sc.plant.control_period
    np.testing.assert_allclose(nom.theta1_hat, 0.8 * TH1, rtol=1e-15)
    np.testing.assert_allclose(nom.theta2_hat, 0.8 * TH2, rtol=1e-15)
    np.testing.assert_allclose(nom.J_predict, SC.bounds["lower"] * VEH.J, rtol=1e-15)
    sc5 = _python_scenario(tmp_path, "uuv_mujoco.laws.nominal:make_nominal",
                           "[controller.params]\nestimate_fraction = 0.5\nkr = 4.0")
    nom5 = sc5.make_controller(VEH)
    np.testing.assert_allclose(nom5.theta1_hat, 0.5 * TH1, rtol=1e-15)
    assert nom5.gains.kr == 4.0 and nom5.gains.kz == SC.gains.kz
    assert um.run(sc).completed


# ---------------------------------------------------------------------------------------------
# the geometric law: attitude errors and desired rates
# ---------------------------------------------------------------------------------------------

def _random_rotation(r):
    return rotation(quat_from_rotvec(r.normal(size=3) * 2.0))


def test_attitude_error_is_zero_when_aligned():
    r = np.random.default_rng(11)
    for _ in range(20):
        R = _random_rotation(r)
        Wd = r.normal(size=3)
        eR, eW = attitude_errors(R, R.copy(), R.T @ R @ Wd, Wd)
        assert np.max(np.abs(eR)) <= 1e-15 and np.max(np.abs(eW)) <= 1e-15 * np.linalg.norm(Wd) * 4
        Rd = _random_rotation(r)
        _, eW = attitude_errors(R, Rd, R.T @ Rd @ Wd, Wd)  # e_Ω = 0 whenever Ω = RᵀR_dΩ_d
        assert np.max(np.abs(eW)) <= 1e-15 * np.linalg.norm(Wd) * 8


def test_attitude_error_is_the_vee_of_the_skew_part_and_the_rotation_vector_to_third_order():
    """R = R_d exp(φ̂): e_R = ½vee(R_dᵀR − RᵀR_d) = sin(θ) φ/θ exactly (θ = ‖φ‖), so
    ‖e_R − φ‖ ≤ θ³/6: the rotation-vector error for small errors."""
    r = np.random.default_rng(12)
    for scale in (1e-1, 1e-2, 1e-4):
        for _ in range(10):
            Rd = _random_rotation(r)
            phi = r.normal(size=3)
            phi *= scale / np.linalg.norm(phi)
            R = Rd @ rotation(quat_from_rotvec(phi))
            eR, _ = attitude_errors(R, Rd, np.zeros(3), np.zeros(3))
            A = Rd.T @ R - R.T @ Rd
            np.testing.assert_allclose(eR, 0.5 * np.array([A[2, 1], A[0, 2], A[1, 0]]), atol=1e-16)
            theta = np.linalg.norm(phi)
            np.testing.assert_allclose(eR, math.sin(theta) / theta * phi, atol=4e-16)
            assert np.linalg.norm(eR - phi) <= theta**3 / 6.0 * (1 + 1e-6) + 4e-16


def _G(t):
    """A smooth thrust demand and its derivatives (any G(t) ≠ 0 will do for the rate machinery)."""
    G = np.array([3.0 + np.sin(0.7 * t), 1.5 * np.cos(1.3 * t), 1.0 + 0.8 * np.sin(0.5 * t + 1.0)])
    dG = np.array([0.7 * np.cos(0.7 * t), -1.95 * np.sin(1.3 * t), 0.4 * np.cos(0.5 * t + 1.0)])
    ddG = np.array([-0.49 * np.sin(0.7 * t), -2.535 * np.cos(1.3 * t), -0.2 * np.sin(0.5 * t + 1.0)])
    return G, dG, ddG


def _desired(t, R):
    Rd, bw = np.empty((3, 3)), np.empty((5, 3))
    desired_attitude(*_G(t), R, Rd, bw)
    return Rd, bw


def test_desired_rates_are_the_derivatives_of_R_d():
    """(G4), (G5) with the present attitude R held fixed, as the law holds it: Ω̂_d = R_dᵀṘ_d and
    Ω̇_d against central differences of R_d(t) and Ω_d(t), ḃ1d, b̈1d against those of b1d(t).
    Step 1e-4 s: truncation ~1e-8 relative, rounding ~1e-12."""
    r = np.random.default_rng(13)
    h = 1e-4
    for t in (0.3, 2.0, 5.5, 9.1):
        R = _random_rotation(r)
        if R[:, 0] @ _G(t)[0] < 0.0:  # the law keeps b1·b1d ≥ 0
            R = R @ np.diag([-1.0, -1.0, 1.0])
        Rd, bw = _desired(t, R)
        (Rp, bp), (Rm, bm) = _desired(t + h, R), _desired(t - h, R)
        dRd = (Rp - Rm) / (2 * h)
        Wd_fd = Rd.T @ dRd
        np.testing.assert_allclose(skew(bw[3]), Wd_fd, atol=2e-7 * (1 + np.abs(bw[3]).max()))
        np.testing.assert_allclose(bw[4], (bp[3] - bm[3]) / (2 * h), atol=2e-7 * (1 + np.abs(bw[4]).max()))
        np.testing.assert_allclose(bw[1], (bp[0] - bm[0]) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(bw[2], (bp[0] - 2 * bw[0] + bm[0]) / h**2, atol=1e-5)
        np.testing.assert_allclose(Rd @ Rd.T, np.eye(3), atol=1e-14)
        np.testing.assert_allclose(Rd[:, 0], bw[0], atol=1e-15)


# ---------------------------------------------------------------------------------------------
# the geometric law on the analytic vector field
# ---------------------------------------------------------------------------------------------

#: an isotropic, undamped vehicle: M = 30 kg I (no added-mass coupling), h = 0 (no damping), the
#: BlueROV2 Heavy's J and g (cancelled exactly when the estimates are true)
ISO = VehicleParams("isotropic", m_rb=13.5, J_rb=VEH.J_rb, M_A=np.full(3, 16.5), J_A=VEH.J_A, h=np.zeros(6),
                    g=VEH.g)


@dataclasses.dataclass(frozen=True)
class HelixBob:
    """p_d = (R cos wt, R sin wt, A sin vt) and four derivatives: ‖p̈_d‖ ≥ R w² > 0 and a snap with
    a component across p̈_d (a plain helix has none: its F turns at a constant rate)."""

    R: float = 5.0
    w: float = 0.3
    A: float = 1.0
    v: float = 0.5

    def rows(self, t):
        R, w, A, v = self.R, self.w, self.A, self.v
        c, s, cz, sz = math.cos(w * t), math.sin(w * t), math.cos(v * t), math.sin(v * t)
        return np.array([[R * c, R * s, A * sz], [-R * w * s, R * w * c, A * v * cz],
                         [-R * w**2 * c, -R * w**2 * s, -A * v**2 * sz], [R * w**3 * s, -R * w**3 * c, -A * v**3 * cz],
                         [R * w**4 * c, R * w**4 * s, A * v**4 * sz]])


def _soft_snap(tr, t):
    """p⁗_d of (48): d/dt of p⃛_d = a f (6k − 54k²s³ + 27k³s⁶), f = exp(−k s³)."""
    out = np.zeros(3)
    k = tr.k
    for i in range(3):
        s = t - tr.tau[i]
        if s >= 0.0:
            jerk = 6 * k - 54 * k * k * s**3 + 27 * k**3 * s**6
            out[i] = tr.amplitude[i] * math.exp(-k * s**3) * (-3 * k * s * s * jerk - 162 * k * k * s * s
                                                              + 162 * k**3 * s**5)
    return out


def _closed_loop(veh, ctrl, ref_of_t, x0, T):
    """(1)-(5) of ``veh`` under ``ctrl`` inside scipy's DOP853 (rtol 1e-11), dense output."""
    def f(t, x):
        xq = x.copy()
        xq[3:7] /= np.linalg.norm(xq[3:7])
        u1, u2 = ctrl.evaluate(t, ref_of_t(t), xq[0:3], xq[3:7], xq[7:10], xq[10:13])
        return vector_field(veh, xq, u1, u2.copy())

    return solve_ivp(f, (0.0, T), x0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True, max_step=0.05)


def _quat_of(R):
    """Unit quaternion (scalar first) of a rotation matrix (scipy: scalar last)."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


def _on_reference(ctrl, ref0):
    """p = p_d, b1 = F/‖F‖ (F = m p̈_d with the errors zero), v = Rᵀṗ_d, ω = Ω_d: the state the law
    tracks from. R: the smallest rotation from I (or from I turned half round about z, if b1 points
    backwards) that takes e1 to b1 (the roll is free)."""
    F = ctrl.M[0] * ref0[2]
    b = F / np.linalg.norm(F)
    base = np.eye(3) if b[0] > 0.0 else np.diag([-1.0, -1.0, 1.0])
    Rd, bw = np.empty((3, 3)), np.empty((5, 3))
    desired_attitude(b, np.zeros(3), np.zeros(3), base, Rd, bw)
    q = _quat_of(Rd)
    v = Rd.T @ ref0[1]
    s = ctrl.terms(0.0, ref0, ref0[0], q, v, np.zeros(3))  # Ω_d does not depend on ω here
    return np.concatenate([ref0[0], q, v, s.Wd])


#: exact tracking: the position error of DOP853 at rtol 1e-11 over 20 s (measured 5.0e-15 m;
#: the central differences below agree to 1.3e-8 with |Ω_d| ≈ 0.3 rad/s, |Ω̇_d| ≈ 0.07 rad/s²)
EXACT_TOL_M = 1e-9


def test_exact_tracking_and_exact_rates_on_an_isotropic_undamped_vehicle():
    """Estimates true, M = m I, h = 0, p⁗_d given, started on the reference: nothing the law
    neglects (A1)-(A2) is there, so the tracking is exact to the integrator's accuracy, and along
    the motion Ω_d, Ω̇_d are the central differences of the law's own R_d(t) and Ω_d(t)."""
    traj = HelixBob()
    ctrl = GeometricController(ISO.M, ISO.J, ISO.g, ISO.h, hold=False)
    x0 = _on_reference(ctrl, traj.rows(0.0))
    sol = _closed_loop(ISO, ctrl, traj.rows, x0, 20.0)
    assert sol.success
    ts = np.linspace(0.0, 20.0, 401)
    err = [np.linalg.norm(sol.sol(t)[0:3] - traj.rows(t)[0]) for t in ts]
    assert max(err) < EXACT_TOL_M, max(err)

    def law_at(t):
        x = sol.sol(t)
        x[3:7] /= np.linalg.norm(x[3:7])
        return ctrl.terms(t, traj.rows(t), x[0:3], x[3:7], x[7:10], x[10:13])

    h = 1e-3
    for t in (1.0, 4.3, 9.7, 15.2):
        s, sp, sm = law_at(t), law_at(t + h), law_at(t - h)
        # truncation ~h²·|Ω⃛| ~1e-7; the dense output's own error ~1e-10/h
        np.testing.assert_allclose(skew(s.Wd), s.Rd.T @ (sp.Rd - sm.Rd) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(s.dWd, (sp.Wd - sm.Wd) / (2 * h), atol=1e-6)
        assert np.max(np.abs(s.eR)) < 1e-9 and np.max(np.abs(s.eW)) < 1e-8
    # the same without p⁗_d, as the closed loops call the law (A2): 4.6e-5 m, measured
    four = _closed_loop(ISO, GeometricController(ISO.M, ISO.J, ISO.g, ISO.h, hold=False),
                        lambda t: traj.rows(t)[:4], x0, 20.0)
    err4 = max(np.linalg.norm(four.sol(t)[0:3] - traj.rows(t)[0]) for t in ts)
    assert 1e-6 < err4 < 1e-4, err4


#: BlueROV2 Heavy, estimates true, default's p_d for 20 s with four rows: measured 8.64e-4 m
#: (2e-14 m on the first 10 s, where only x moves and nothing neglected is there)
TRUE_PARAMS_TOL_M = 1.5e-3


def test_tracking_on_default_with_true_parameters_is_bounded_by_what_is_neglected():
    """The BlueROV2 Heavy with every estimate true, default's soft start (48), the law as the
    closed loops call it (four rows: p⁗_d taken as 0), started on the reference (at rest at 0).

    Exact while only x moves (F ∥ b1 ∥ e1, ω = 0): 2e-14 m on [0, 10). From t = 10 s the y
    stage starts with a jump of p⃛_d (0.06 m/s³) that no bounded torque follows at once, and
    (A1) drops ω̇ from the derivatives of the damping and coupling terms. Measured over [0, 12] s,
    estimates true, p⁗_d given: 1.2e-4 m on the isotropic undamped vehicle (the jump alone),
    1.5e-3 m isotropic with the BlueROV's damping, 3.5e-4 m with its M and no damping; over the
    20 s here 8.64e-4 m, and giving p⁗_d changes that by 2e-6 m."""
    tr = SC.trajectory
    ctrl = GeometricController(VEH.M, VEH.J, VEH.g, VEH.h, hold=False)
    x0 = np.concatenate([np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.zeros(6)])
    sol = _closed_loop(VEH, ctrl, tr.sample, x0, 20.0)
    assert sol.success
    ts = np.linspace(0.0, 20.0, 2001)
    err = np.array([np.linalg.norm(sol.sol(t)[0:3] - tr.sample(t)[0]) for t in ts])
    assert err[ts < 10.0].max() < 1e-12
    assert err.max() < TRUE_PARAMS_TOL_M, err.max()
    snap = _closed_loop(VEH, GeometricController(VEH.M, VEH.J, VEH.g, VEH.h, hold=False),
                        lambda t: np.vstack([tr.sample(t), _soft_snap(tr, t)[None]]), x0, 20.0)
    err5 = np.array([np.linalg.norm(snap.sol(t)[0:3] - tr.sample(t)[0]) for t in ts])
    assert abs(err5.max() - err.max()) < 1e-5  # (A2) is not where the error comes from


def test_soft_snap_is_the_derivative_of_the_jerk():
    tr = SoftStart(amplitude=(5.0, 5.0, 2.0), k=0.002, tau=(0.0, 10.0, 20.0))
    for t in (3.0, 12.0, 27.0):
        np.testing.assert_allclose(_soft_snap(tr, t), (tr.sample(t + 1e-5)[3] - tr.sample(t - 1e-5)[3]) / 2e-5,
                                   rtol=1e-6, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# the geometric law as a controller
# ---------------------------------------------------------------------------------------------

def test_geometric_law_uses_only_the_estimates():
    geo = make_geometric(VEH, SC)
    th1h, th2h = SC.estimates(VEH)
    np.testing.assert_array_equal(geo.theta1_hat, th1h)
    np.testing.assert_array_equal(geo.J_hat, th2h[0:3])
    np.testing.assert_array_equal(geo.g_hat, th2h[3:9])
    np.testing.assert_array_equal(geo.M, VEH.M)
    assert not np.allclose(geo.J_hat, VEH.J) and not np.allclose(geo.theta1_hat, VEH.h)
    geo5 = make_geometric(VEH, SC, estimate_fraction=0.5)
    np.testing.assert_allclose(geo5.theta1_hat, 0.5 * TH1, rtol=1e-15)
    with pytest.raises(TypeError, match="unknown parameter"):
        make_geometric(VEH, SC, kp=1.0)
    with pytest.raises(ValueError, match="F1 must exceed F0"):
        make_geometric(VEH, SC, F0=2.0, F1=1.0)


def test_make_geometric_from_a_scenario_file(tmp_path):
    sc = _python_scenario(tmp_path, "uuv_mujoco.laws.geometric:make_geometric",
                          "[controller.params]\nkx = 150.0")
    geo = sc.make_controller(VEH)
    assert isinstance(geo, GeometricController) and geo.kx == 150.0
    np.testing.assert_allclose(geo.theta1_hat, 0.8 * TH1, rtol=1e-15)  # no [estimates]: 0.8
    np.testing.assert_allclose(geo.J_hat, 0.8 * VEH.J, rtol=1e-15)
    res = um.run(sc)
    assert res.completed and res.summary()["controller"] == "geometric (Lee et al. 2010)"


def test_geometric_law_without_the_hold_is_memoryless():
    geo = make_geometric(VEH, SC, hold=False)
    outs = []
    for order in (STATES, STATES[::-1]):
        outs.append({t: (geo.evaluate(t, _sample(SC.trajectory, t), x[0:3], x[3:7], x[7:10], x[10:13])[0],
                         geo.out.copy()) for t, x in order})
    for t in outs[0]:
        assert outs[0][t][0] == outs[1][t][0] and np.array_equal(outs[0][t][1], outs[1][t][1])


def test_geometric_hold_has_hysteresis_and_reset_clears_it():
    geo = make_geometric(VEH, SC)
    p, q, v, w = np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3)
    ref = np.zeros((4, 3))
    assert not geo.steering
    for F, steer in ((1.0, False), (3.0, True), (1.0, True), (0.1, False), (1.0, False)):
        ref[2] = [0.0, F / VEH.M[0], 0.0]  # F = m1 p̈_d, across b1
        geo.evaluate(0.0, ref, p, q, v, w)
        assert geo.steering is steer, (F, steer)
    s = geo.terms(0.0, ref, p, q, v, w)
    assert not s.steering and np.array_equal(s.Rd, np.eye(3)) and np.all(s.Wd == 0.0)
    ref[2] = [0.0, 3.0 / VEH.M[0], 0.0]
    geo.evaluate(0.0, ref, p, q, v, w)
    assert geo.steering
    geo.reset()
    assert not geo.steering


#: measured on default, MuJoCo RK4 at 10 ms: final 1.8 mm (where the parking cycle of (G8) is at
#: 60 s; at most 1.2 cm after 40 s), max 0.083 m (at 7.7 s), |u2| at most 1.85 N m while p_d moves
#: (t < 30 s), k_R = 45 N m in the re-aims at rest
GEO_FINAL_M, GEO_MAX_M, GEO_U2_MOVING_NM, GEO_PARKED_M = 0.02, 0.1, 3.0, 0.02


def test_geometric_law_flies_default_on_mujoco():
    geo = make_geometric(VEH, SC)
    assert isinstance(geo, ControllerProtocol)
    res = um.run(SC, controller=geo)
    assert res.completed, res.message
    e = res.position_error
    assert e[-1] < GEO_FINAL_M and e.max() < GEO_MAX_M, (e[-1], e.max())
    moving = res.t < 30.0
    assert np.abs(res.u2[moving]).max() < GEO_U2_MOVING_NM
    assert e[res.t > 40.0].max() < GEO_PARKED_M
    assert res.summary()["peak_u2_Nm"] <= geo.kR * 1.01  # a re-aim from 90° off: k_R |e_R| = k_R
    s = res.summary()
    assert s["theorem1"].startswith("not applicable") and s["bound_holds"] is None
    assert s["controller"] == "geometric (Lee et al. 2010)" and not res.paper_law
