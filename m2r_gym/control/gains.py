"""The gains of every controller, as frozen dataclasses validated on construction.

They live apart from the controllers so that ``control/config.py`` (which loads them from YAML) and the
controllers (which take their defaults from it) import in one direction: gains ← config ← controllers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_LEAD = 0.1  # [s] the longest reference lead an adaptive gain set may have


@dataclass(frozen=True)
class AdaptiveGains:
    """Gains of :class:`FuzzyRobustAdaptiveController` (the ``adaptive`` section of ``configs/controller.yaml``)."""

    lam: float
    kd: float
    w: float
    phi: float
    gamma: float
    theta_max: float
    sets: int
    q_range: float
    qd_range: float
    #: [s] the reference lead: the law tracks ``q_d(t + lead)`` (its derivatives too), compensating the control
    #: delay it knows the hardware has (0: none; tuned with ``m2r tune --realism``; Track-v0's references)
    lead: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.lead <= MAX_LEAD:
            raise ValueError(f"lead: expected a time in [0, {MAX_LEAD}] s, got {self.lead}")
        for name in ("lam", "kd", "gamma", "theta_max", "q_range", "qd_range"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be positive, got {getattr(self, name)}")
        for name in ("w", "phi"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: must be non-negative, got {getattr(self, name)}")
        if self.sets < 2:
            raise ValueError(f"sets: need at least 2 fuzzy sets per input, got {self.sets}")


def _check_gains(gains: object, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(gains, name)
        if not (np.isfinite(value) and value >= 0):
            raise ValueError(f"{name}: must be a finite non-negative gain, got {value}")


@dataclass(frozen=True)
class PDGains:
    """``τ = K_p e + K_d ė (+ G0(q))``."""

    kp: float
    kd: float
    gravity_compensation: bool

    def __post_init__(self) -> None:
        _check_gains(self, ("kp", "kd"))


@dataclass(frozen=True)
class ComputedTorqueGains:
    """``τ = M0 (q̈_d + K_p e + K_d ė) + C0 q̇ + G0``."""

    kp: float
    kd: float

    def __post_init__(self) -> None:
        _check_gains(self, ("kp", "kd"))
