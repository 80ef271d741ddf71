"""The evaluation protocol (``configs/protocol.yaml``): which assemblies and episode seeds every method sees.

Three sets, each drawn with its own seed: ``test`` (the test split; only ``m2r compare`` on final agents),
``validation`` (train split; checkpoint selection and every development decision) and ``tuning`` (train
split; ``m2r tune``). Every set has the same number of assemblies of each module count: those are the
strata of the bootstrap (:mod:`m2r_gym.evaluation.statistics`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from m2r_gym.dynamics.classes import SPLITS, dynamics_signature, split_of
from m2r_gym.robot import schema
from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.params import ConfigError
from m2r_gym.robot.sampling import sample_assembly
from m2r_gym.util.resources import CONFIGS

#: the first seed of the episodes a per-assembly search (a gait, an oracle's gains) runs on, ``SEARCH_SEED + k``:
#: above every set's seeds (``seed + 1000·a + e``), so no evaluated episode is one a search was fitted to
SEARCH_SEED = 900_000

DEFAULT_PROTOCOL = CONFIGS / "protocol.yaml"
PROTOCOLS = {"m2r_gym/Track-v0": DEFAULT_PROTOCOL, "m2r_gym/Reach-v0": CONFIGS / "protocol_reach.yaml",
             "m2r_gym/Locomotion-v0": CONFIGS / "protocol_locomotion.yaml"}  # fmt: skip
#: the protocol keys of the success thresholds, one per task: a protocol has exactly one
SUCCESS_KEYS = ("success_rms", "success_distance", "success_speed")
PATIENCE = 300  # draws without a new dynamics class before a stratum reuses the classes it found


def held_out_assemblies(
    split: str,
    seed: int,
    module_counts: tuple[int, ...],
    per_count: int,
    locked_terminal: bool = True,
    repeat: bool = True,
    accept: Callable[[Assembly], bool] | None = None,
) -> list[Assembly]:
    """``per_count`` assemblies of ``split`` for each module count, stratum by stratum, fixed by ``seed``.

    Within a stratum the assemblies are distinct dynamics classes (:func:`m2r_gym.dynamics.classes.dynamics_signature`):
    dynamically identical assemblies are drawn once. A stratum whose split has fewer classes than
    ``per_count`` (2 modules with a locked leaf have 5 classes, 1 of them test) cycles through the classes it
    found, taking another assembly of the class where there is one; each draw still gets its own episodes.
    With ``repeat=False`` such a stratum has only its distinct classes. ``accept`` can reject draws (the
    paper's experiments reject assemblies that their reference drives into themselves).
    """
    if split not in SPLITS:
        raise ValueError(f"split: expected one of {SPLITS}, got {split!r}")
    if per_count < 1:
        raise ValueError(f"per_count: expected at least 1, got {per_count}")
    out = []
    for n in module_counts:
        rng = np.random.default_rng([seed, n])
        classes: dict[str, dict[str, Assembly]] = {}  # signature → canonical hash → assembly, in draw order
        stale = 0
        while len(classes) < per_count and stale < PATIENCE:
            asm = sample_assembly(rng, n_modules=(n, n), locked_terminal=locked_terminal)
            if not asm.actuated or split_of(asm) != split or (accept is not None and not accept(asm)):
                continue
            members = classes.setdefault(dynamics_signature(asm), {})
            stale = 0 if not members else stale + 1
            members.setdefault(asm.canonical_hash(), asm)
        if not classes:
            raise ValueError(f"no {split}-split assembly of {n} modules found")
        pools = [list(members.values()) for members in classes.values()]
        count = per_count if repeat else len(pools)
        out += [pools[k % len(pools)][(k // len(pools)) % len(pools[k % len(pools)])] for k in range(count)]
    return out


@dataclass(frozen=True)
class EpisodeSet:
    """One set of the protocol: assemblies of ``split`` and ``episodes`` seeds each."""

    name: str
    split: str
    seed: int
    assemblies_per_count: int
    episodes: int


@dataclass(frozen=True)
class Protocol:
    """The evaluation protocol: env, episode length, module counts, the three episode sets, the bootstrap,
    and what success is (``success_rms`` for tracking, ``success_distance`` for reaching, ``success_speed`` for
    locomotion)."""

    version: int
    env: str
    episode_seconds: float
    module_counts: tuple[int, ...]
    locked_terminal: bool
    sets: dict[str, EpisodeSet]
    bootstrap: dict[str, Any]  #: ``reps``, ``seed``, ``confidence``: the keyword arguments of the statistics
    success_rms: float | None = None  #: [rad]: a tracking episode succeeds when stable with an RMS error below it
    success_speed: float | None = None  #: [m/s]: a locomotion episode succeeds when it travels faster, unflipped
    success_distance: float | None = None  #: [m]: a reaching episode succeeds when stable and its tip ends closer

    @property
    def success(self) -> float:
        """The success threshold of the protocol's task, whichever of the three it is."""
        return next(getattr(self, k) for k in SUCCESS_KEYS if getattr(self, k) is not None)

    @property
    def n_modules(self) -> tuple[int, int]:
        """The module-count range of the protocol (the agents' padding)."""
        return min(self.module_counts), max(self.module_counts)

    def assemblies(self, name: str) -> list[Assembly]:
        """The assemblies of set ``name``, stratum by stratum (see :func:`held_out_assemblies`)."""
        s = self.episode_set(name)
        return list(_assemblies(s.split, s.seed, self.module_counts, s.assemblies_per_count, self.locked_terminal))

    def strata(self, name: str) -> np.ndarray:
        """The module count of each assembly of set ``name``."""
        return np.array([a.n_modules for a in self.assemblies(name)])

    def seeds(self, name: str) -> list[list[int]]:
        """Every episode seed of set ``name``, ``[assembly][episode]`` (see :meth:`episode_seed`)."""
        n_assemblies, n_episodes = len(self.assemblies(name)), self.episode_set(name).episodes
        return [[self.episode_seed(name, a, e) for e in range(n_episodes)] for a in range(n_assemblies)]

    def episode_seed(self, name: str, assembly: int, episode: int) -> int:
        """The seed of episode ``episode`` on assembly ``assembly`` of set ``name``: ``seed + 1000·a + e``."""
        return self.episode_set(name).seed + 1000 * assembly + episode

    def episode_set(self, name: str) -> EpisodeSet:
        if name not in self.sets:
            raise ValueError(f"set: expected one of {tuple(self.sets)}, got {name!r}")
        return self.sets[name]

    @classmethod
    def from_dict(cls, doc: Any, where: str = "protocol") -> Protocol:
        """Strict: missing or unknown keys and wrong types raise :class:`ConfigError` naming the field."""
        keys = {"version", "env", "episode_seconds", "module_counts", "locked_terminal", "sets", "bootstrap"}
        doc = schema.check_keys(doc, keys, set(SUCCESS_KEYS), where, ConfigError)
        success = {k: schema.as_float(doc[k], f"{where}.{k}", ConfigError) for k in SUCCESS_KEYS if k in doc}
        if len(success) != 1:
            raise ConfigError(f"{where}: expected one of success_rms (tracking), success_distance (reaching) or "
                              "success_speed (locomotion)")  # fmt: skip
        sets = schema.check_keys(doc["sets"], {"test", "validation", "tuning"}, set(), f"{where}.sets", ConfigError)
        parsed = {}
        for name, d in sets.items():
            d = schema.check_keys(d, {"split", "seed", "assemblies_per_count", "episodes"}, set(),
                                  f"{where}.sets.{name}", ConfigError)  # fmt: skip
            if d["split"] not in SPLITS:
                raise ConfigError(f"{where}.sets.{name}.split: expected one of {SPLITS}, got {d['split']!r}")
            counts = [schema.as_int(d[k], f"{where}.sets.{name}.{k}", ConfigError) for k in
                      ("seed", "assemblies_per_count", "episodes")]  # fmt: skip
            if min(counts[1:]) < 1:
                raise ConfigError(f"{where}.sets.{name}: assemblies_per_count and episodes must be at least 1")
            parsed[name] = EpisodeSet(name, d["split"], *counts)
        if parsed["test"].split != "test" or parsed["validation"].split != "train" or parsed["tuning"].split != "train":
            raise ConfigError(f"{where}.sets: test must use the test split, validation and tuning the train split")
        counts = doc["module_counts"]
        if not isinstance(counts, list) or not counts or any(isinstance(n, bool) or not isinstance(n, int) or n < 2
                                                              for n in counts):  # fmt: skip
            raise ConfigError(f"{where}.module_counts: expected a list of module counts ≥ 2, got {counts!r}")
        boot = schema.check_keys(doc["bootstrap"], {"reps", "seed", "confidence"}, set(), f"{where}.bootstrap",
                                 ConfigError)  # fmt: skip
        return cls(version=schema.as_int(doc["version"], f"{where}.version", ConfigError), env=str(doc["env"]),
                   episode_seconds=float(doc["episode_seconds"]), module_counts=tuple(sorted(counts)),
                   locked_terminal=bool(doc["locked_terminal"]), **success, sets=parsed,
                   bootstrap={"reps": schema.as_int(boot["reps"], f"{where}.bootstrap.reps", ConfigError),
                              "seed": schema.as_int(boot["seed"], f"{where}.bootstrap.seed", ConfigError),
                              "confidence": float(boot["confidence"])})  # fmt: skip

    @classmethod
    def from_yaml(cls, path: str | Path = DEFAULT_PROTOCOL) -> Protocol:
        doc = schema.load_file(path, ConfigError, "yaml")
        return cls.from_dict(doc, where=Path(path).name)


@cache
def _assemblies(split: str, seed: int, counts: tuple[int, ...], per: int, locked: bool) -> list[Assembly]:
    return held_out_assemblies(split, seed, counts, per, locked)


@cache
def default_protocol(env: str = "m2r_gym/Track-v0") -> Protocol:
    """The shipped protocol of ``env``: ``configs/protocol.yaml`` (Track-v0), ``configs/protocol_reach.yaml`` or
    ``configs/protocol_locomotion.yaml``."""
    if env not in PROTOCOLS:
        raise ValueError(f"env: expected one of {tuple(PROTOCOLS)}, got {env!r}")
    return Protocol.from_yaml(PROTOCOLS[env])
