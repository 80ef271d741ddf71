"""Controller gains: one parameter set for every configuration, in two versions.

``"paper"`` (``configs/controller.yaml``) holds the hand-picked gains of the paper reproduction;
``"tuned"`` (``configs/tuned.yaml``, written by ``m2r tune``) holds gains tuned for every controller with
the same Optuna budget on train-split assemblies (docs/tuning.md). Either way a controller is never
re-tuned per assembly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from m2r_gym.control.gains import AdaptiveGains, ComputedTorqueGains, PDGains
from m2r_gym.robot import schema
from m2r_gym.robot.params import ConfigError
from m2r_gym.util.resources import CONFIGS

# the paper's gains, those tuned on the ideal plant, and those tuned with the paper's hardware effects on
# (``m2r tune all --realism paper``)
GAIN_SETS = {"paper": CONFIGS / "controller.yaml", "tuned": CONFIGS / "tuned.yaml",
             "tuned_realism": CONFIGS / "tuned_realism.yaml"}  # fmt: skip
DEFAULT_CONFIG = GAIN_SETS["paper"]
SECTIONS = {"adaptive": AdaptiveGains, "adaptive_model_free": AdaptiveGains, "computed_torque": ComputedTorqueGains,
            "pd": PDGains}  # fmt: skip


@dataclass(frozen=True)
class ControllerConfig:
    """The gains of every controller (``adaptive_model_free`` defaults to ``adaptive``'s), and for a tuned
    set the summary of its study (``study``: free-form, not read by any controller)."""

    adaptive: AdaptiveGains
    computed_torque: ComputedTorqueGains
    pd: PDGains
    adaptive_model_free: AdaptiveGains | None = None
    study: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if self.adaptive_model_free is None:
            object.__setattr__(self, "adaptive_model_free", self.adaptive)

    def gains(self, controller: str) -> AdaptiveGains | ComputedTorqueGains | PDGains:
        """The gains of ``controller`` (a name of :data:`m2r_gym.control.CONTROLLERS`)."""
        if controller not in SECTIONS:
            raise ValueError(f"controller: expected one of {tuple(SECTIONS)}, got {controller!r}")
        return getattr(self, controller)

    @classmethod
    def from_dict(cls, doc: Any, where: str = "controller") -> ControllerConfig:
        """Strict: missing or unknown keys and wrong types raise :class:`ConfigError` naming the field."""
        doc = schema.check_keys({} if doc is None else doc, {"adaptive", "computed_torque", "pd"},
                                {"adaptive_model_free", "study"}, where, ConfigError)  # fmt: skip
        study = doc.get("study") or {}
        if not isinstance(study, dict):
            raise ConfigError(f"{where}.study: expected a mapping, got {type(study).__name__}")
        sections = {k: schema.flat_dataclass(SECTIONS[k], v, f"{where}.{k}", ConfigError)
                    for k, v in doc.items() if k != "study"}  # fmt: skip
        return cls(**sections, study=study)

    @classmethod
    def from_yaml(cls, path: str | Path = DEFAULT_CONFIG) -> ControllerConfig:
        """Load a YAML file with ``yaml.safe_load``."""
        doc = schema.load_file(path, ConfigError, "yaml")
        return cls.from_dict(doc, where=Path(path).name)


@cache
def controller_config(gains: str = "paper") -> ControllerConfig:
    """A shipped gain set: ``"paper"`` (``configs/controller.yaml``) or ``"tuned"`` (``configs/tuned.yaml``)."""
    if gains not in GAIN_SETS:
        raise ValueError(f"gains: expected one of {tuple(GAIN_SETS)}, got {gains!r}")
    return ControllerConfig.from_yaml(GAIN_SETS[gains])
