"""Controller parameters from ``configs/controller.yaml``: one set for every configuration."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from m2r_gym import schema
from m2r_gym.control.adaptive import AdaptiveGains
from m2r_gym.control.classical import ComputedTorqueGains, PDGains
from m2r_gym.params import ConfigError

DEFAULT_CONFIG = Path(__file__).resolve().parents[1] / "configs" / "controller.yaml"


@dataclass(frozen=True)
class ControllerConfig:
    """The gains of every controller."""

    adaptive: AdaptiveGains
    computed_torque: ComputedTorqueGains
    pd: PDGains

    @classmethod
    def from_dict(cls, doc: Any, where: str = "controller") -> ControllerConfig:
        """Strict: missing or unknown keys and wrong types raise :class:`ConfigError` naming the field."""
        sections = {"adaptive": AdaptiveGains, "computed_torque": ComputedTorqueGains, "pd": PDGains}
        doc = schema.check_keys({} if doc is None else doc, set(sections), set(), where, ConfigError)
        return cls(**{k: schema.flat_dataclass(sections[k], v, f"{where}.{k}", ConfigError) for k, v in doc.items()})

    @classmethod
    def from_yaml(cls, path: str | Path = DEFAULT_CONFIG) -> ControllerConfig:
        """Load a YAML file with ``yaml.safe_load``."""
        doc = schema.load_document(schema.read_text(path, ConfigError), "yaml", ConfigError)
        return cls.from_dict(doc, where=Path(path).name)


@cache
def controller_config() -> ControllerConfig:
    """The shipped ``configs/controller.yaml``."""
    return ControllerConfig.from_yaml(DEFAULT_CONFIG)
