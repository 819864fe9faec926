"""Metric functions on synthetic signals with known answers."""

import numpy as np
import pytest
from scipy import signal as sps

from sea_control.analysis.metrics import (
    bound_fraction,
    frequency_response,
    normalised_error,
    rendered_stiffness,
    table2_row,
    windowed_l2,
)


def test_windowed_l2_of_a_constant():
    t = np.arange(0, 10, 1e-3)
    starts, norms = windowed_l2(t, np.full_like(t, 3.0), 2.0)
    assert starts.tolist() == pytest.approx([0, 2, 4, 6, 8])
    assert norms == pytest.approx(np.full(5, 3.0 * np.sqrt(2.0)))


def test_pure_stiffness_renders_k_at_all_frequencies():
    fs, k = 1000.0, 1075.0
    rng = np.random.default_rng(0)
    x = rng.standard_normal(60_000) * 1e-3
    f, h, coh = frequency_response(-x, -k * x, fs)  # input -x_L, output F_L = -K x_L... = K(-x_L)
    band = (f > 0.2) & (f < 50)
    assert np.abs(h[band]) == pytest.approx(np.full(band.sum(), k), rel=1e-9)
    assert np.min(coh[band]) > 0.999


def test_known_transfer_function_is_recovered():
    fs = 1000.0
    b, a = sps.butter(2, 20.0, fs=fs)
    rng = np.random.default_rng(1)
    u = rng.standard_normal(200_000)
    y = sps.lfilter(b, a, u)
    f, h, _ = frequency_response(u, y, fs, nperseg=4096)
    _, h_true = sps.freqz(b, a, worN=f, fs=fs)
    band = (f > 1) & (f < 60)
    assert np.abs(h[band]) == pytest.approx(np.abs(h_true[band]), rel=0.03)


def test_table2_columns_on_a_perfect_rendering():
    t = np.arange(0, 10, 1e-3)
    x = -0.00425 + 0.00425 * np.cos(np.pi * t)
    k_d = 2150.0
    row = table2_row(x, -k_d * x, np.linspace(0, 0.01, t.size), np.zeros_like(t), x, k_d, 1075.0)
    assert row.x_l_error == 0.0 and row.f_l_error == 0.0
    assert row.percent_zs_above == 100.0 and row.e_p_dissipated == pytest.approx(0.01)
    assert rendered_stiffness(-k_d * x, x, 2e-4) == pytest.approx(np.full(np.sum(np.abs(x) >= 2e-4), k_d))
    assert normalised_error(2 * x, x) == pytest.approx(1.0)


def test_bound_fraction_counts_samples_with_any_estimate_on_a_bound():
    est = {"a": np.array([0.0, 0.5, 0.5, 1.0]), "b": np.array([5.0, 5.0, 10.0, 5.0])}
    assert bound_fraction(est, {"a": (0.0, 1.0), "b": (0.0, 10.0)}) == 0.75
    assert bound_fraction(est, {"a": (-1.0, 2.0), "b": (0.0, 20.0)}) == 0.0


def test_growth_rate_of_a_damped_and_a_growing_oscillation():
    from sea_control.analysis.metrics import growth_rate

    t = np.arange(0, 10, 1e-3)
    for sigma in (-0.7, 0.0, 0.35):
        x = np.exp(sigma * t) * np.sin(2 * np.pi * 7.3 * t)
        assert growth_rate(t, x) == pytest.approx(sigma, abs=0.01)
