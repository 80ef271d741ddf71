"""Physical parameters of the unit module, loaded from ``configs/module.yaml``."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from m2r_gym.robot import schema
from m2r_gym.robot.lie import box_inertia, spatial_inertia
from m2r_gym.util.resources import CONFIGS

DEFAULT_CONFIG = CONFIGS / "module.yaml"


class ConfigError(ValueError):
    """A configuration file or mapping is malformed; the message names the field."""


@dataclass(frozen=True)
class BlockParams:
    """One rigid U-block: mass, centre of mass in the block frame, and the box its inertia is taken from."""

    mass: float
    com: tuple[float, float, float]
    box: tuple[float, float, float]

    @cached_property
    def inertia(self) -> np.ndarray:
        """Principal moments about the centre of mass (axes aligned with the block frame)."""
        return box_inertia(self.mass, np.array(self.box))

    @cached_property
    def spatial_inertia(self) -> np.ndarray:
        """6×6 spatial inertia ``𝒢_b`` in the block frame (``[ω; v]`` order)."""
        return spatial_inertia(self.mass, np.array(self.com), self.inertia)


@dataclass(frozen=True)
class ModuleParams:
    """Geometry, inertia and actuation of the M2rBot unit module (docs/assemblies.md).

    ``d`` is the distance from the shaft centre to each connector face, so modules sit on a cubic
    lattice of spacing ``2d``. ``collision_half`` is the half-size of the collision cube, a little
    less than ``d`` so that lattice neighbours do not touch at ``q = 0``.
    """

    d: float = 0.05
    ua: BlockParams = field(default_factory=lambda: BlockParams(0.30, (-0.015, 0.0, 0.0), (0.07, 0.10, 0.10)))
    ub: BlockParams = field(default_factory=lambda: BlockParams(0.20, (0.02, 0.0, 0.0), (0.06, 0.08, 0.08)))
    q_limit: float = math.pi / 2
    torque_limit: float = 10.0
    armature: float = 0.005
    damping: float = 0.05
    frictionloss: float = 0.0
    collision_half: float = 0.045

    def __post_init__(self) -> None:
        positive = ("d", "q_limit", "torque_limit", "collision_half")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name}: must be positive, got {getattr(self, name)!r}")
        for name in ("armature", "damping", "frictionloss"):
            if getattr(self, name) < 0:
                raise ConfigError(f"{name}: must be non-negative, got {getattr(self, name)!r}")
        if self.collision_half > self.d:
            raise ConfigError(f"collision_half: must not exceed d={self.d}, got {self.collision_half}")
        for name in ("ua", "ub"):
            block = getattr(self, name)
            if block.mass <= 0 or min(block.box) <= 0:
                raise ConfigError(f"{name}: mass and box sizes must be positive")

    @classmethod
    def from_dict(cls, doc: Any, where: str = "module") -> ModuleParams:
        """Build from a mapping; every key is optional, unknown keys and wrong types are errors."""
        scalars = {"d", "q_limit", "torque_limit", "armature", "damping", "frictionloss", "collision_half"}
        doc = schema.check_keys(doc, set(), scalars | {"ua", "ub"}, where, ConfigError)
        kwargs: dict[str, Any] = {k: schema.as_float(doc[k], f"{where}.{k}", ConfigError) for k in scalars & set(doc)}
        for name in ("ua", "ub"):
            if name in doc:
                kwargs[name] = _block_from_dict(doc[name], f"{where}.{name}")
        return cls(**kwargs)

    @classmethod
    def from_yaml(cls, path: str | Path = DEFAULT_CONFIG) -> ModuleParams:
        """Load a YAML file (``yaml.safe_load``: no code in the file is ever executed)."""
        doc = schema.load_file(path, ConfigError, "yaml")
        return cls.from_dict(doc or {}, where=str(Path(path).name))

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping that :meth:`from_dict` reads back."""
        return dataclasses.asdict(self)


def _block_from_dict(doc: Any, where: str) -> BlockParams:
    doc = schema.check_keys(doc, {"mass", "com", "box"}, set(), where, ConfigError)
    return BlockParams(
        mass=schema.as_float(doc["mass"], f"{where}.mass", ConfigError),
        com=schema.as_vector(doc["com"], f"{where}.com", ConfigError, 3),
        box=schema.as_vector(doc["box"], f"{where}.box", ConfigError, 3),
    )


def default_params() -> ModuleParams:
    """The parameters of ``configs/module.yaml`` shipped with the package."""
    return _DEFAULT


_DEFAULT = ModuleParams.from_yaml(DEFAULT_CONFIG)
