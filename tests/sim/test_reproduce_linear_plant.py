"""The linear plant of `paper_linear`: compiled == reference loop, Merritt's TFs, validation."""

from __future__ import annotations

import numpy as np
import pytest

from jumboctl.errors import ParameterError
from jumboctl.sim import load_scenario
from jumboctl.sim._linear_plant import (
    LinearPlantParams,
    continuous_ss,
    discretise,
    from_derived,
    linear_params,
    simulate_any,
    transfer_functions,
)


@pytest.fixture(scope="module")
def short():
    # 1.5 s with the impact at 1 s: both the step and the load path, cheap for the reference loop
    sc = load_scenario("paper_linear")
    return sc.with_updates({"duration": 1.5, "disturbance.t0": 1.0})


@pytest.mark.parametrize("controller", ["fuzzy", "pid"])
def test_compiled_linear_loop_equals_reference(short, controller: str) -> None:
    a = simulate_any(short, controller, engine="compiled")
    b = simulate_any(short, controller, engine="reference")
    for col in ("x", "y", "u", "kp", "ki", "kd"):
        # atol 1e-10 (u up to ~100 units): with the exact inference the two paths differ by a
        # few 1e-12 in u where u crosses zero (floating-point order), nowhere else
        np.testing.assert_allclose(a.column(col), b.column(col), rtol=1e-9, atol=1e-10, err_msg=col)
    assert a.meta["plant_model"] == "linear"


def test_simulate_dispatches_on_plant_model(short) -> None:
    from jumboctl.sim import simulate

    a = simulate(short, "pid")
    b = simulate_any(short, "pid")
    np.testing.assert_array_equal(a.x, b.x)
    assert a.meta.get("plant_model") == "linear"


def test_state_space_is_the_transfer_function() -> None:
    lp = LinearPlantParams(
        velocity_gain=0.01, omega_h=40.0, zeta_h=0.3, leak_pole=0.7, compliance=1e-6, mass=300.0
    )
    am, bm, cm = continuous_ss(lp, 150.0, 0.8)
    x_u, x_f = transfer_functions(lp, 150.0, 0.8)
    for w in (0.1, 3.0, 40.0, 400.0):
        s = 1j * w
        g = cm @ np.linalg.solve(s * np.eye(len(am)) - am, bm)
        assert g[0] == pytest.approx(complex(x_u(s)), rel=1e-9)
        assert g[1] == pytest.approx(complex(x_f(s)), rel=1e-9)
    # DC: the leakage pole makes the plant type 0: x/u = Kv / a, x/F = c / a
    g0 = -cm @ np.linalg.solve(am, bm)
    assert g0[0] == pytest.approx(lp.velocity_gain / lp.leak_pole)
    assert g0[1] == pytest.approx(lp.compliance / lp.leak_pole)


def test_zero_order_hold_discretisation_is_exact_for_held_input() -> None:
    from scipy.integrate import solve_ivp

    lp = LinearPlantParams(
        velocity_gain=0.01, omega_h=40.0, zeta_h=0.3, leak_pole=0.7, compliance=1e-6, mass=300.0
    )
    am, bm, _ = continuous_ss(lp, 150.0, 0.8)
    ad, bd = discretise(am, bm, 1e-3)
    z0 = np.array([0.1, -2.0, 1e-3, 0.02, 0.5])
    u = np.array([3.0, 500.0])
    sol = solve_ivp(lambda t, z: am @ z + bm @ u, (0, 1e-3), z0, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(ad @ z0 + bd @ u, sol.y[:, -1], rtol=1e-8, atol=1e-12)


def test_from_derived_matches_merritt_tfs_for_the_pure_integrator() -> None:
    # a = 0: the linear plant is Merritt's X/Xv and X/F_L of jumboctl.hydraulics (F = -F_L)
    from jumboctl.hydraulics import derived, load_joint, merritt_tfs

    joint = load_joint(str(load_scenario("paper").resolve_joint()))
    d = derived(joint, x=0.25, xv=0.1)
    lp = from_derived(d, joint.amplifier.gain)
    assert lp.leak_pole == 0.0
    x_xv, x_fl = merritt_tfs(d, joint.oil.bulk_modulus)
    # a spool 10^4 x faster than the frequencies compared: its lag is below 1e-4 there
    x_u, x_f = transfer_functions(lp, 1e6, 1.0)
    for w in (0.5, 5.0, 50.0):
        s = 1j * w
        assert complex(x_u(s)) == pytest.approx(joint.amplifier.gain * complex(x_xv(s)), rel=1e-4)
        assert complex(x_f(s)) == pytest.approx(-complex(x_fl(s)), rel=1e-6)
    # a load spring K gives the leakage pole a = K Kce / A^2
    assert from_derived(d, 0.1, 1e5).leak_pole == pytest.approx(1e5 * d.Kce / d.A1**2)


def test_bad_linear_table_names_the_key() -> None:
    sc = load_scenario("paper_linear")
    bad = sc.with_updates({"plant.linear.omega_h": -1.0})
    with pytest.raises(ParameterError, match=r"plant\.linear\.omega_h"):
        linear_params(bad)
    data = dict(sc.plant.linear)
    data.pop("mass")
    with pytest.raises(ParameterError, match=r"plant\.linear\.mass"):
        linear_params(sc.with_updates({"plant.linear": data}))


def test_linear_model_rejects_a_load_spring() -> None:
    sc = load_scenario("paper_linear").with_updates({"plant.load_stiffness": 1e4})
    with pytest.raises(ParameterError, match=r"plant\.load_stiffness"):
        simulate_any(sc, "pid")
