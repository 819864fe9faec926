"""The paper's claims, checked on the offline simulator with the shipped scenarios."""

from dataclasses import replace

import numpy as np
import pytest

from sea_control.analysis import experiments as ex
from sea_control.analysis.metrics import table2_row
from sea_control.core.config import from_mapping
from sea_control.core.impedance import ImpedanceConfig
from sea_control.core.scenario import load_scenarios, scenario_from_mapping
from sea_control.core.simulator import simulate
from sea_control.paths import scenario_dir

SC = scenario_dir()
K = 1075.0


# Every MRAC claim is checked with the paper's Eq. (17) (robust: none) and the shipped robust law.
LAWS = ["none", "sigma"]


@pytest.fixture(scope="module", params=LAWS)
def fig7(request):
    return ex.run_fig7(SC / "fig7_mrac_adaptation.yaml", mrac={"robust": request.param})


def test_fig7_mrac_error_falls_substantially(fig7):
    w = np.array(fig7["windowed_error"])
    assert w.size == 15
    assert w[-1] < 0.2 * w[0]  # falls by at least 5x over 30 s (same-sample error)
    assert np.mean(w[-3:]) < np.mean(w[:3])  # and the trend is down, not one lucky window


def test_fig7_estimates_stay_bounded(fig7):
    r = fig7["_results"]["fig7"]
    for key in ("j_hat", "b_hat", "k_hat", "mu1_hat", "mu2_hat"):
        assert np.all(np.isfinite(r[f"ctrl.{key}"]))
    assert 0.05 <= r["ctrl.j_hat"].min() and r["ctrl.j_hat"].max() <= 5.0
    assert 100.0 <= r["ctrl.k_hat"].min() and r["ctrl.k_hat"].max() <= 10000.0
    # The spring estimate moves from 1.5 K toward K (model following needs it).
    assert abs(fig7["final_estimates"]["k_hat"] - K) < 0.25 * K


@pytest.fixture(scope="module", params=LAWS)
def fig8(request):
    return ex.run_fig8(SC / "fig8_dob_vs_mrac.yaml", mrac={"robust": request.param})


def test_fig8_mrac_bounded_and_converging_for_every_ratio(fig8):
    for ratio in ("1.0", "1.5", "2.0", "2.5"):
        t = fig8["trials"][f"mrac_k{ratio}"]
        assert not t["unstable"]
        w = np.array(t["windowed_error"])
        assert w[-1] <= w[0] * 1.05  # trends down (or is already at its floor for K_hat = K)
    for ratio in ("1.5", "2.0", "2.5"):
        w = fig8["trials"][f"mrac_k{ratio}"]["windowed_error"]
        assert w[-1] < 0.5 * w[0]


def test_fig8_dob_degrades_with_ratio(fig8):
    last = [fig8["trials"][f"dob_k{r}"]["last"] for r in ("1.0", "1.5", "2.0")]
    assert last[0] < last[1] < last[2]


def test_dob_loses_stability_at_a_critical_ratio_where_mrac_does_not():
    """Growth-rate scan in steps of 0.05 (1 tick, the shipped scenario): σ crosses zero near
    K_hat/K = 2.60."""
    path = SC / "fig8_dob_vs_mrac.yaml"
    crit = ex.dob_critical_ratio(path, start=2.3)
    print(f"\nDOB critical K_hat/K = {crit}")
    assert crit is not None and 2.55 < crit["critical"] <= crit["first_unstable"] <= 2.65
    assert crit["sigma_before"] <= 0.0 < crit["sigma"]
    base = next(iter(load_scenarios(path).values()))
    for law in LAWS:
        mrac = simulate(
            replace(
                base,
                controller_name="mrac",
                controller_params={"k_hat0": crit["first_unstable"] * K, "robust": law},
            )
        )
        assert not ex.is_unstable(mrac)
        w = ex.model_error_windows(mrac)
        assert w[-1] < w[0]


def test_dob_critical_ratio_falls_with_command_delay():
    base = next(iter(load_scenarios(SC / "fig8_dob_vs_mrac.yaml").values()))
    sigma = [ex.dob_growth_rate(base, 2.55, delay) for delay in (0, 1, 2, 3)]
    assert sigma[0] < sigma[1] < sigma[2] < sigma[3]
    assert sigma[1] < 0.0 < sigma[3]  # 2.55 is stable at 1 tick, unstable at 3


LOAD = {
    "type": "motion",
    "motion": {"type": "offset_cosine", "amplitude": 0.00425, "frequency": 0.5, "offset": -0.00425},
}


def _impedance_run(ctrl: str, stiffness: float, ipc: bool, duration: float = 20.0):
    imp = {
        "stiffness": stiffness,
        "stiffness_star": 0.1 * K,
        "e_lower": 0.001,
        "e_upper": 0.05,
        "ipc_enabled": ipc,
    }
    return simulate(
        scenario_from_mapping(
            {"duration": duration, "controller": {"type": ctrl}, "load": LOAD, "impedance": imp}
        )
    )


def test_rendering_above_k_without_ipc_is_not_passive():
    r = _impedance_run("pi", 2 * K, ipc=False)
    assert r["imp.energy"].min() < -0.005


def test_ipc_keeps_energy_above_its_bound():
    r = _impedance_run("pi", 2 * K, ipc=True)
    e_l = 0.001
    # Bound set by E_L: what Z_d* can release after E_P reaches E_L (½ K_d* x_max²).
    bound = min(0.0, e_l) - 0.5 * 0.1 * K * np.max(np.abs(r["theta_l"])) ** 2
    assert r["imp.energy"].min() >= bound
    assert r["imp.f"].max() > 0.5  # the iPC did act


def test_rendering_below_k_is_passive():
    r = _impedance_run("pi", 0.5 * K, ipc=False)
    assert r["imp.energy"].min() >= -1e-9


@pytest.mark.parametrize("ctrl", ["pi", "dob", "mrac"])
def test_ipc_works_with_every_torque_controller(ctrl):
    with_ipc = _impedance_run(ctrl, 2 * K, ipc=True)
    without = _impedance_run(ctrl, 2 * K, ipc=False)
    assert with_ipc["imp.energy"].min() > without["imp.energy"].min()
    assert with_ipc["imp.energy"].min() > -0.01  # bounded near zero, not drained
    assert np.max(np.abs(with_ipc["tau_l"])) < 20.0


@pytest.fixture(scope="module")
def table2():
    runs = {}
    all_sc = load_scenarios(SC / "table2_ipc_settings.yaml")
    for name in ("baseline", "e_u_0.01", "e_u_0.1"):
        runs[name] = simulate(replace(all_sc[f"table2/{name}"], duration=40.0))
    mean_path = np.mean([r["theta_l"] for r in runs.values()], axis=0)
    return {
        n: table2_row(r["theta_l"], r["tau_l"], r["imp.energy"], r["imp.f"], mean_path, 2 * K, K)
        for n, r in runs.items()
    }


def test_table2_lower_e_upper_is_more_aggressive(table2):
    base, low = table2["baseline"], table2["e_u_0.01"]
    assert low.percent_zs_above > base.percent_zs_above
    assert low.f_l_error < base.f_l_error
    assert low.f_mean < base.f_mean


def test_table2_higher_e_upper_is_more_conservative(table2):
    base, high = table2["baseline"], table2["e_u_0.1"]
    assert high.percent_zs_above <= base.percent_zs_above
    assert high.f_l_error > base.f_l_error
    assert high.f_mean > base.f_mean


def test_bad_impedance_settings_are_refused():
    from sea_control.core.errors import ConfigError

    with pytest.raises(ConfigError, match="E_L .* must be < E_U"):
        from_mapping(ImpedanceConfig, {"e_lower": 0.05, "e_upper": 0.05})
    with pytest.raises(ConfigError) as err:
        from_mapping(ImpedanceConfig, {"stiffness_star": -1.0})
    assert err.value.field == "stiffness_star"


@pytest.fixture(scope="module")
def fig10():
    runs = load_scenarios(SC / "fig10_multisine.yaml")
    return {
        name.split("/")[-1]: simulate(replace(sc, duration=20.0))
        for name, sc in runs.items()
        if name.endswith(("no_ipc_0.5k", "no_ipc_1.5k", "ipc_ep0_0"))
    }


def _magnitude_over_k(r, freqs):
    from sea_control.analysis.metrics import frequency_response

    f, h, coh = frequency_response(-r["theta_l"], r["tau_l"], 1.0 / r.scenario.dt)
    idx = [int(np.argmin(np.abs(f - x))) for x in freqs]
    return np.abs(h[idx]) / K, coh[idx]


def test_fig10_ipc_response_lies_between_z_star_and_z_d(fig10):
    freqs = [0.2, 0.5, 1.0, 2.0, 4.0]
    low, c_low = _magnitude_over_k(fig10["no_ipc_0.5k"], freqs)
    high, c_high = _magnitude_over_k(fig10["no_ipc_1.5k"], freqs)
    ipc, c_ipc = _magnitude_over_k(fig10["ipc_ep0_0"], freqs)
    assert min(c_low.min(), c_high.min()) > 0.9  # the paper's coherence criterion
    assert np.all(low * 0.95 <= ipc) and np.all(ipc <= high * 1.05)
    assert low[0] == pytest.approx(0.5, abs=0.05) and high[0] == pytest.approx(1.5, abs=0.08)


def test_fig10_rendering_1_5k_without_ipc_is_not_passive_with_it_is(fig10):
    assert fig10["no_ipc_1.5k"]["imp.energy"].min() < -0.1
    assert fig10["ipc_ep0_0"]["imp.energy"].min() >= -1e-9
