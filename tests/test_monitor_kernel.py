"""The batched monitors (:func:`uuv_mujoco.monitors.batched_monitors`, one compiled pass) give
what the row-by-row monitors (:func:`uuv_mujoco.closed_loop.monitors_reference`) give, on every row.

Bit for bit, except the two mismatch margins (14) and (29): the row-by-row path forms Y1θ̃1 and
Y2θ̃2 with numpy's stacked ``matmul``, which hands each row to BLAS (dgemv, with the summation
order and fused multiply-adds of whichever kernel the CPU selects), while the kernel sums left to
right with separate roundings. The two differ by rounding only; the bound is derived at
:data:`DOT_ULPS`.
"""

import math

import numpy as np
import pytest

from uuv_mujoco.closed_loop import monitors_reference as monitors
from uuv_mujoco.closed_loop import run
from uuv_mujoco.monitors import batched_monitors
from uuv_mujoco.paper.controller import theta2
from uuv_mujoco.paper.fast import O_RHO1_V, O_RHO2, FastController
from uuv_mujoco.paper.trajectory import Helix, Lawnmower, SoftStart
from uuv_mujoco.plant.model_file import load_vehicle
from uuv_mujoco.scenario import load_scenario

U = 2.0**-53  # unit roundoff of float64

#: quantities of the monitors that are formed by the same float operations in the same order on both paths
EXACT = ("V", "V_bound", "margin_bound", "margin_eq40")
#: the margins with a dot product y_i = Σ_j Y_ij θ̃_j inside (n terms a row), and n
DOTS = {"margin_rho1": 6, "margin_rho2": 23}


def DOT_ULPS(n: int) -> float:
    """The bound on |Δ margin| in units of U·(S + ρ), S = Σ_ij |Y_ij θ̃_j|, for n-term rows.

    Any summation order of n products, fused or not, is within γ_n S_i of y_i (γ_n = nu/(1 − nu)):
    two orders differ by ≤ 2γ_n S_i, so their norms by ≤ Σ_i 2γ_n S_i = 2γ_n S. Each path's
    √((y0² + y1²) + y2²) adds ≤ (γ_3/2 + u)‖y‖ ≤ 2.5u S, i.e. 5u S for the pair; the final
    ρ − ‖y‖ rounds once on each path, ≤ 2u(ρ + S). Total ≤ (2n + 8)u(S + ρ) to first order
    (20u for (14), 54u for (29)); at random states the largest seen is about 3u(S + ρ).
    """
    return 2.0 * n / (1.0 - n * U) + 8.0


def _scale(law, vehicle, t, x, trajectory):
    """Per row: S = Σ_ij |Y_ij θ̃_j| for Y1 and Y2, and ρ1(‖v‖), ρ2 (the terms the margins are made of)."""
    c = FastController(law.M, law.gains, law.theta1_hat, law.theta2_hat, law.rho1, law.rho2, trajectory,
                       dt=None, J_predict=law.J_predict)
    th1 = vehicle.theta1
    t1 = c.theta1_hat - th1
    t2 = theta2(vehicle.J, vehicle.g, th1) - c.theta2_hat
    out = {k: np.zeros(len(t)) for k in DOTS}
    s = np.zeros((4, 3))
    for k in range(len(t)):
        trajectory.sample(t[k], s)
        xk = x[k]
        c.evaluate(t[k], s, xk[0:3], xk[3:7], xk[7:10], xk[10:13])
        out["margin_rho1"][k] = np.abs(c.Y1 * t1).sum() + c.out[O_RHO1_V]
        out["margin_rho2"][k] = np.abs(c.Y2 * t2).sum() + c.out[O_RHO2]
    return out


def _bits(a):
    return np.ascontiguousarray(a, float).view(np.uint64)


def assert_same_monitors(law, vehicle, t, x, trajectory, what: str):
    """batched_monitors against closed_loop.monitors on the same rows: keys, constants, every array."""
    ref, ref_c = monitors(law, vehicle, t, x, trajectory)
    new, new_c = batched_monitors(law, vehicle, t, x, trajectory)
    assert list(new) == list(ref), f"{what}: keys {list(new)} != {list(ref)}"
    assert new_c == ref_c, f"{what}: constants differ"
    assert new["start"] == ref["start"], f"{what}: start {new['start']} != {ref['start']}"
    assert new["margin_eq41"] == ref["margin_eq41"], f"{what}: margin_eq41"
    for key in EXACT + tuple(DOTS):
        assert new[key].shape == ref[key].shape == (len(t),), f"{what}: {key} shape {new[key].shape}"
    for key in EXACT:
        bad = np.nonzero(_bits(new[key]) != _bits(ref[key]))[0]
        if len(bad):
            k = bad[0]
            pytest.fail(f"{what}: {key} differs in {len(bad)} of {len(t)} rows, first row {k} (t = {t[k]:.6g} s): "
                        f"{float(ref[key][k])!r} row by row, {float(new[key][k])!r} batched")
    scale = _scale(law, vehicle, t, x, trajectory)
    for key, n in DOTS.items():
        tol = DOT_ULPS(n) * U * scale[key]
        d = np.abs(new[key] - ref[key])
        same_nan = np.isnan(new[key]) & np.isnan(ref[key])
        bad = np.nonzero(~((d <= tol) | same_nan))[0]
        if len(bad):
            k = bad[0]
            pytest.fail(f"{what}: {key} differs in {len(bad)} of {len(t)} rows beyond {DOT_ULPS(n):.0f}u(S + ρ), "
                        f"first row {k} (t = {t[k]:.6g} s): {float(ref[key][k])!r} row by row, "
                        f"{float(new[key][k])!r} batched, "
                        f"|Δ| = {d[k]:.3g} > {tol[k]:.3g}")


def _run(sc):
    res = run(sc)
    assert len(res.t) >= 2, res.message
    return res


RUNS = {
    "default": lambda: load_scenario("default").replace(duration=5.0),
    "paper": lambda: load_scenario("paper").replace(duration=1.0),  # diverges at 2 ms as printed (README)
    "noisy": lambda: load_scenario("default").replace(duration=5.0, sensor_noise=(0.01, 0.005, 0.002), seed=7),
    # the built-in trajectories, far from the vehicle at t = 0 (the runs diverge: extreme rows)
    "helix": lambda: load_scenario("default").replace(duration=5.0, trajectory=Helix()),
    "lawnmower": lambda: load_scenario("default").replace(duration=5.0, trajectory=Lawnmower()),
    # and starting on the vehicle (the runs complete)
    "helix_tracked": lambda: load_scenario("default").replace(duration=10.0, trajectory=Helix(centre=(-5.0, 0.0, 0.0))),
    "lawnmower_tracked": lambda: load_scenario("default").replace(duration=10.0, trajectory=Lawnmower(period=200.0)),
}


@pytest.mark.parametrize("name", RUNS)
def test_batched_monitors_match_the_row_by_row_monitors_on_a_run(name):
    sc = RUNS[name]()
    res = _run(sc)
    assert_same_monitors(res.law_obj, res.vehicle, res.t, res.x, sc.trajectory, name)


def test_the_paper_law_monitored_on_a_completed_run_matches():
    """Section V's law (published bounding functions (51)-(52)) over the default run's rows."""
    sc = RUNS["default"]()
    res = _run(sc)
    paper = load_scenario("paper")
    law = paper.controller(res.vehicle, form="continuous")
    assert_same_monitors(law, res.vehicle, res.t, res.x, paper.trajectory, "paper law on default rows")


def _random_rows(rng, n):
    """States from rest to violent: unit q, v and ω at 1e-3 to 1e2 per row, times over a minute."""
    x = np.empty((n, 13))
    size = 10.0 ** rng.uniform(-3.0, 2.0, size=(n, 1))
    x[:, 0:3] = 10.0 * rng.normal(size=(n, 3))
    q = rng.normal(size=(n, 4))
    x[:, 3:7] = q / np.linalg.norm(q, axis=1, keepdims=True)
    x[:, 7:10] = size * rng.normal(size=(n, 3))
    x[:, 10:13] = size * rng.normal(size=(n, 3))
    return np.sort(rng.uniform(0.0, 60.0, n)), x


@pytest.mark.parametrize("traj", [SoftStart(), Helix(), Lawnmower()], ids=lambda tr: type(tr).__name__)
@pytest.mark.parametrize("scenario", ["default", "paper"])
def test_batched_monitors_match_at_random_states(scenario, traj):
    sc = load_scenario(scenario).replace(trajectory=traj)
    veh = load_vehicle(sc.vehicle)
    law = sc.controller(veh, form="continuous")
    t, x = _random_rows(np.random.default_rng(12), 3000)
    assert_same_monitors(law, veh, t, x, traj, f"{scenario} law, {type(traj).__name__}, random states")


class _Unpacked:
    """A trajectory without a packed form (no ``native()``): sampled in Python, row by row."""

    def __init__(self, inner):
        self.inner = inner

    def sample(self, t, out=None):
        return self.inner.sample(t, out)

    def speed_bound(self):
        return self.inner.speed_bound()


def test_a_trajectory_without_a_packed_form_gives_the_same_bits():
    sc = RUNS["lawnmower_tracked"]()
    res = _run(sc)
    packed, _ = batched_monitors(res.law_obj, res.vehicle, res.t, res.x, sc.trajectory)
    unpacked, _ = batched_monitors(res.law_obj, res.vehicle, res.t, res.x, _Unpacked(sc.trajectory))
    for key in EXACT + tuple(DOTS):
        assert np.array_equal(_bits(packed[key]), _bits(unpacked[key])), key
    assert_same_monitors(res.law_obj, res.vehicle, res.t, res.x, _Unpacked(sc.trajectory), "unpacked lawnmower")


def test_a_scenario_stands_for_its_law_and_a_non_paper_law_is_refused():
    sc = RUNS["default"]()
    res = _run(sc)
    a, ca = batched_monitors(sc, res.vehicle, res.t, res.x)
    b, cb = monitors(sc, res.vehicle, res.t, res.x)
    assert ca == cb and a["start"] == b["start"]
    assert np.array_equal(_bits(a["V"]), _bits(b["V"]))
    with pytest.raises(TypeError, match="paper's law"):
        batched_monitors(object(), res.vehicle, res.t, res.x, sc.trajectory)


def test_dot_bound_is_the_stated_number():
    assert math.isclose(DOT_ULPS(6), 20.0, rel_tol=1e-12) and math.isclose(DOT_ULPS(23), 54.0, rel_tol=1e-12)
