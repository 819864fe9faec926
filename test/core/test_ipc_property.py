"""Property: with the iPC, the observed energy never goes below its bound, for any motion and settings.

The load is moved along arbitrary sums of sines and the impedance is rendered
ideally (τL at sample k is Z'_d from sample k−1 at the current position), so the
bound is exact: once E_P ≤ E_L the iPC renders Z_d*, which can release at most
½ K_d* x_max², plus at most two samples of energy flow at the crossing.
"""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sea_control.core.impedance import ImpedanceConfig, ImpedanceController
from sea_control.core.types import SeaState

DT = 1e-3

sines = st.lists(
    st.tuples(st.floats(1e-4, 0.01), st.floats(0.1, 5.0), st.floats(0.0, 2 * math.pi)), min_size=1, max_size=4
)


@settings(max_examples=150, deadline=None)
@given(
    motion=sines,
    k_d=st.floats(0.0, 10_000.0),
    k_star=st.floats(0.0, 1075.0),
    b_d=st.floats(0.0, 100.0),
    b_star=st.floats(0.0, 50.0),
    e_lower=st.floats(1e-4, 0.05),
    width=st.floats(1e-4, 0.1),
    e_initial=st.floats(-0.01, 0.1),
)
def test_energy_never_below_bound(motion, k_d, k_star, b_d, b_star, e_lower, width, e_initial):
    cfg = ImpedanceConfig(
        stiffness=k_d,
        damping=b_d,
        stiffness_star=k_star,
        damping_star=b_star,
        e_lower=e_lower,
        e_upper=e_lower + width,
        e_initial=e_initial,
    )
    imp = ImpedanceController(cfg, DT)
    t = np.arange(0, 4.0, DT)
    x = sum(a * np.sin(2 * np.pi * f * t + p) for a, f, p in motion)
    v = sum(a * 2 * np.pi * f * np.cos(2 * np.pi * f * t + p) for a, f, p in motion)
    x_max, v_max = float(np.max(np.abs(x))), float(np.max(np.abs(v)))
    k_max, b_max = max(k_d, k_star), max(b_d, b_star)
    step_flow = (k_max * x_max + b_max * v_max) * v_max * DT
    bound = min(e_initial, e_lower) - 0.5 * k_star * x_max**2 - 2 * step_flow - 1e-12
    k_prev, b_prev = imp.k_rendered, imp.b_rendered
    lowest = math.inf
    for tk, xk, vk in zip(t, x, v):
        tau_l = -k_prev * xk - b_prev * vk  # ideal rendering of the previous sample's Z'_d
        imp.step(SeaState(float(tk), 0.0, 0.0, float(xk), float(vk), 0.0, tau_l))
        k_prev, b_prev = imp.k_rendered, imp.b_rendered
        lowest = min(lowest, imp.energy)
    assert lowest >= bound


@settings(max_examples=100, deadline=None)
@given(e_p=st.floats(-1.0, 1.0), e_lower=st.floats(0.0, 0.5), width=st.floats(1e-6, 0.5))
def test_blend_is_eq30(e_p, e_lower, width):
    from sea_control.core.impedance import ipc_blend

    e_upper = e_lower + width
    f = ipc_blend(e_p, e_lower, e_upper)
    assert 0.0 <= f <= 1.0
    if e_p >= e_upper:
        assert f == 0.0
    elif e_p <= e_lower:
        assert f == 1.0
    else:
        assert math.isclose(f, (e_upper - e_p) / (e_upper - e_lower))
