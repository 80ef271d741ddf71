"""Controller gains: one parameter set for every configuration, in shipped versions or a file of your own.

``"paper"`` (``configs/controller.yaml``) holds the hand-picked gains of the paper reproduction;
``"tuned"`` (``configs/tuned.yaml``, the default everywhere: :data:`DEFAULT_GAINS`) holds gains tuned for every
controller with the same Optuna budget on train-split assemblies (docs/tuning.md); ``"tuned_realism"`` the same
tuned with the paper's hardware effects on. A YAML file of the same format (``m2r tune --out FILE``) can stand
wherever a name does. Either way a controller is never re-tuned per assembly.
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
DEFAULT_GAINS = "tuned"  # the gain set of every controller, env and command that is not given one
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
    def from_yaml(cls, path: str | Path) -> ControllerConfig:
        """Load a YAML file with ``yaml.safe_load``."""
        doc = schema.load_file(path, ConfigError, "yaml")
        return cls.from_dict(doc, where=Path(path).name)


def controller_config(gains: str | Path = DEFAULT_GAINS) -> ControllerConfig:
    """A gain set: the name of a shipped one (:data:`GAIN_SETS`: ``"tuned"``, ``"paper"``, ``"tuned_realism"``;
    read once) or a YAML file of their format, such as ``m2r tune --out FILE`` writes (read at every call)."""
    if isinstance(gains, str) and gains in GAIN_SETS:
        return _shipped(gains)
    if Path(gains).suffix.lower() not in (".yaml", ".yml"):
        raise ValueError(f"gains: expected one of {tuple(GAIN_SETS)} or a .yaml file, got {str(gains)!r}")
    return ControllerConfig.from_yaml(gains)


@cache
def _shipped(name: str) -> ControllerConfig:
    return ControllerConfig.from_yaml(GAIN_SETS[name])
