"""Offline lockstep simulator: the core controllers against the plant, faster than real time.

Each 1 kHz tick does what the live suite does, in the same order: sample the
plant, run the impedance controller (if any) and the torque controller on that
sample, and apply the command ``command_delay`` ticks later: 0 applies it at once,
1 at the next tick as the driver does, 2-3 models late answers of the live loop
(up to :data:`~.scenario.MAX_COMMAND_DELAY`).

Given a ``backend`` (anything with the driver backends' ``exchange(tau) -> SeaState``,
e.g. the CAN backend against the twin: :mod:`sea_control.hardware.lockstep`), each
tick is one exchange instead, so the samples carry the wire's quantisation and
timing; ``command_delay`` 1 is then the driver's own tick.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

import numpy as np

from .controllers import TorqueController, make_controller
from .impedance import ImpedanceController
from .plant import SeaPlant
from .scenario import Scenario
from .setpoint import SlewLimiter
from .signals import make_signal
from .types import SeaState

__all__ = ["Exchanger", "SimResult", "simulate", "build_plant"]


class Exchanger(Protocol):
    """A backend the simulator can step: apply ``tau`` over the next period, return this tick's sample."""

    def exchange(self, tau: float) -> SeaState: ...


@dataclass
class SimResult:
    """Every signal of a run as arrays of equal length, one sample per tick.

    ``signals`` holds ``t, theta_a, omega_a, theta_l, omega_l, tau_a`` (applied),
    ``tau_l`` (measured spring torque), ``tau_ld`` (desired load torque),
    ``command`` (controller output), ``ctrl.<name>`` for the torque controller's
    telemetry and ``imp.<name>`` for the impedance controller's.
    """

    scenario: Scenario
    signals: dict[str, np.ndarray]
    wall_time: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> np.ndarray:
        return self.signals[key]

    @property
    def real_time_factor(self) -> float:
        return self.scenario.duration / self.wall_time if self.wall_time > 0 else float("inf")


def build_plant(sc: Scenario) -> SeaPlant:
    """The scenario's plant and load, in its initial state."""
    plant = SeaPlant(sc.plant, sc.load, sc.dt, sc.substeps)
    plant.reset(**sc.initial)
    return plant


def simulate(
    sc: Scenario,
    progress: Callable[[float], None] | None = None,
    backend: Exchanger | None = None,
    plant: SeaPlant | None = None,
) -> SimResult:
    """Run one scenario to its end and return all signals.

    ``backend`` (with the ``plant`` it drives) replaces stepping the plant directly:
    the command computed from tick k's sample goes out at exchange k + ``command_delay``.
    """
    import time

    wall0 = time.perf_counter()
    if plant is None:
        plant = build_plant(sc)
    plant.tabulate_load(sc.duration + 2 * sc.dt)
    ctrl: TorqueController[Any] = make_controller(sc.controller_name, sc.controller_params, sc.dt)
    imp = ImpedanceController(sc.impedance, sc.dt) if sc.impedance is not None else None
    n = int(round(sc.duration / sc.dt))
    times = np.arange(n) * sc.dt + plant.t
    setpoints = make_signal(sc.setpoint).values(times).tolist()

    ctrl_keys = list(ctrl.telemetry())
    imp_keys = list(imp.telemetry()) if imp else []
    cols = ["t", "theta_a", "omega_a", "theta_l", "omega_l", "tau_a", "tau_l", "tau_ld", "command"]
    rows: list[tuple[float, ...]] = []
    ctrl_rows: list[tuple[float, ...]] = []
    imp_rows: list[tuple[float, ...]] = []
    # Commands in flight, oldest first: the plant applies pending[0] (zero before the first
    # arrives); a backend's exchange applies what it is given over the period after it.
    pending = deque([0.0] * (sc.command_delay - (backend is not None)))
    report_every = max(1, n // 100)
    sent = 0.0
    slew = SlewLimiter(sc.setpoint_rate_limit) if sc.setpoint_rate_limit > 0 else None
    for k in range(n):
        s = plant.measure() if backend is None else backend.exchange(sent)
        tau_ld = imp.step(s) if imp is not None else setpoints[k]
        if slew is not None:
            tau_ld = slew.update(tau_ld, sc.dt)  # the controller node's setpoint_rate_limit
        u = ctrl.step(s, tau_ld)
        rows.append((*s, tau_ld, u))
        ctrl_rows.append(tuple(ctrl.telemetry().values()))
        if imp is not None:
            imp_rows.append(tuple(imp.telemetry().values()))
        if pending:
            pending.append(u)
            u = pending.popleft()
        if backend is None:
            plant.step(u)
        else:
            sent = u
        if progress is not None and k % report_every == 0:
            progress(k / n)
    signals = dict(zip(cols, np.array(rows).T))
    signals.update(zip((f"ctrl.{c}" for c in ctrl_keys), np.array(ctrl_rows).reshape(n, -1).T))
    if imp_rows:
        signals.update(zip((f"imp.{c}" for c in imp_keys), np.array(imp_rows).T))
    return SimResult(sc, signals, time.perf_counter() - wall0)
