"""The interface every torque controller implements, and bumpless transfer.

A controller is an explicit-state step function (docs/design.md): ``step(state,
tau_ld) -> tau_a``, ``reset()``, and ``reconfigure(params)`` which validates a
whole new config and swaps it in at the next cycle without a jump in the command.
``hold(applied, state)`` tells it that the actuator is not applying its
commands (see :mod:`.hold`): it re-aligns its dynamic states, keeps what it
adapted, and resumes from the applied torque without a jump.
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from typing import Any, ClassVar, Generic, Mapping, TypeVar

from ..config import from_mapping
from ..types import SeaState

__all__ = ["TorqueController", "BUMPLESS_TIME_CONSTANT"]

C = TypeVar("C")

#: Time constant [s] with which the offset that keeps the command continuous
#: after a gain change or a controller switch decays to zero.
BUMPLESS_TIME_CONSTANT = 0.05


class TorqueController(ABC, Generic[C]):
    """Base class: maps a measured state and a desired load torque τL,d to τA.

    Parameters
    ----------
    config
        A validated config dataclass of the subclass's ``config_type``.
    dt
        Control period [s].
    """

    name: ClassVar[str]
    config_type: ClassVar[type]

    def __init__(self, config: C, dt: float = 1e-3) -> None:
        self.config: C = config
        self.dt = dt
        self._decay = math.exp(-dt / BUMPLESS_TIME_CONSTANT)
        self._bump = 0.0
        self._bump_pending = False
        self._held = False
        self.last_command = 0.0
        self._configure(config)
        self.reset()

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None = None, dt: float = 1e-3) -> "TorqueController[C]":
        """Build from a plain mapping (YAML, ROS parameters); unknown keys and bad values raise."""
        return cls(from_mapping(cls.config_type, params), dt)

    def step(self, state: SeaState, tau_ld: float, adapt: bool = True) -> float:
        """One control cycle: the actuator torque command for this sample.

        ``adapt=False`` marks a catch-up step for a driver tick whose sample was
        missed, stepped with a repeat of a measurement that is (or was) also
        stepped with ``adapt=True``: dynamic states (reference model, filters,
        integrators) advance one tick, adapted parameters do not, so that each
        measurement is adapted on once.
        """
        u = self._compute(state, tau_ld) if adapt else self._catch_up(state, tau_ld)
        if self._bump_pending:
            self._bump = self.last_command - u
            self._bump_pending = False
            if self._held:  # one decay step in: the command differs from the held torque (see hold)
                self._bump *= self._decay
                self._held = False
        out = u + self._bump
        self._bump *= self._decay
        self.last_command = out
        return out

    def reconfigure(self, params: Mapping[str, Any]) -> None:
        """Validate ``params`` as a whole new config and apply it bumplessly.

        Raises :class:`~sea_control.core.errors.ConfigError` and changes nothing
        if the new config is invalid. Keys not given keep their current values.
        """
        merged = {**dataclasses.asdict(self.config), **dict(params)}  # type: ignore[call-overload]
        new: C = from_mapping(self.config_type, merged)
        self._configure(new)
        self.config = new
        self._bump_pending = True

    def continue_from(self, last_command: float, state: SeaState) -> None:
        """Take over from another controller: align internal states to ``state`` and
        keep the command continuous from ``last_command`` (bumpless switching)."""
        self._align(state)
        self.last_command = last_command
        self._bump_pending = True

    def hold(self, applied: float, state: SeaState) -> None:
        """The actuator applied ``applied`` instead of this controller's command (driver
        inactive, emergency stop, watchdog, torque limit): align the dynamic states to
        ``state``, keep adapted parameters, continue the command from ``applied``.

        Without it, integrators wind up and an adaptive law adapts to a torque that
        was never applied; on resume the wound-up command would apply as a step.
        The next command is one bumpless decay step (``dt``/50 ms) from ``applied``
        toward the law, so that it differs from the held torque unless the law
        asks for exactly that: a driver that keeps holding stays recognisable
        (:class:`~sea_control.core.controllers.hold.SubstitutionDetector`).
        """
        self._hold_align(state)
        self.last_command = applied
        self._bump_pending = True
        self._held = True

    def reset(self) -> None:
        """Forget all internal states (adapted estimates return to their initial values)."""
        self._bump = 0.0
        self._bump_pending = False
        self._held = False
        self.last_command = 0.0
        self._reset()

    @abstractmethod
    def _configure(self, config: C) -> None:
        """Derive coefficients from a validated config, keeping internal states."""

    @abstractmethod
    def _reset(self) -> None:
        """Reset internal states."""

    @abstractmethod
    def _compute(self, state: SeaState, tau_ld: float) -> float:
        """The control law proper."""

    def _catch_up(self, state: SeaState, tau_ld: float) -> float:
        """A step that advances dynamic states but adapts nothing (default: the law itself)."""
        return self._compute(state, tau_ld)

    def _align(self, state: SeaState) -> None:
        """Initialise internal states from a measured state (default: reset)."""
        self._reset()

    def _hold_align(self, state: SeaState) -> None:
        """Align dynamic states to ``state`` during a hold, keeping adapted ones (default: ``_align``)."""
        self._align(state)

    @abstractmethod
    def telemetry(self) -> dict[str, float]:
        """Internal signals for the ``controller_state`` topic (stable key order)."""
