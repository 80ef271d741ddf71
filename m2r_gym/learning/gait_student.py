"""``GaitStudent``: a morphology-conditioned gait, distilled from the expert library (``cpg_distilled``).

The expert library (:mod:`m2r_gym.search.experts`) holds a per-module gait searched with CMA-ES for each of
many training assemblies. The student learns the map *assembly → gait*, so that an assembly never
searched gets a gait in one forward pass: it is a :class:`~m2r_gym.control.cpg.GaitSource`, which
Locomotion-v0 takes as its ``gait`` (``gait=GaitStudent.load(name)``). It reads the assembly's Locomotion-v0
observation at rest (:func:`observation_of`, no env built) as :class:`~m2r_gym.policies.ModularPolicy` does
(docs/policies.md): one token per module (:class:`~m2r_gym.policies.ModuleTokens`), mixed by a
:class:`~m2r_gym.policies.TreeTransformer`, the same weights for any assembly size. A head shared by
every module gives that module's amplitude and phase; a head on the mean of the tokens and the module
count gives the frequency. ``baselines/distill.py`` trains it.

Outputs stay in the gait search's box (:data:`~m2r_gym.control.cpg.GAIT_BOUNDS`): amplitude
``A = lo + (hi − lo)·sigmoid(z)``, frequency ``log f = log lo + (log hi − log lo)·sigmoid(z)`` (octaves
matter, not hertz), and the phase as a unit vector ``(cos φ, sin φ)`` (no wrap-around at ±π to learn).
Phases are relative to the base module's: adding one angle to every phase is the same gait shifted in
time, so the targets (:func:`gait_targets`) subtract the base's phase and the student's base phase is
0 by construction.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch
from torch import nn

from m2r_gym.control.cpg import GAIT_BOUNDS, ModuleGait
from m2r_gym.envs.locomotion import LocomotionEnv
from m2r_gym.envs.observation import observation_space, rest_observation
from m2r_gym.policies.encoders import TreeTransformer
from m2r_gym.policies.tokens import ModuleTokens
from m2r_gym.robot.assembly import Assembly
from m2r_gym.util.resources import AGENTS

SHIPPED = AGENTS  #: the shipped agents' folder
ALGO = "gait_student"  #: run.json's ``algo`` of a student's folder
SLOTS = 8  #: joint and module slots of the observation: Locomotion-v0's largest assembly (8 modules)
AMPLITUDE, FREQUENCY = GAIT_BOUNDS["amplitude"], GAIT_BOUNDS["frequency"]
LOG_FREQUENCY = (float(np.log(FREQUENCY[0])), float(np.log(FREQUENCY[1])))


def observation_of(asm: Assembly) -> dict[str, np.ndarray]:
    """``asm``'s Locomotion-v0 observation at rest (``SLOTS`` joint and module slots), built without an env
    (:func:`~m2r_gym.envs.observation.rest_observation`): its morphology and the pose it rests in. Nominal
    masses and no payload, so the observation is the assembly's alone, not one episode's random draw (a mass
    draw can tip a robot onto another face)."""
    return rest_observation(asm, SLOTS, SLOTS, LocomotionEnv.base, LocomotionEnv.task_dim)


def stack(observations: list[dict[str, np.ndarray]]) -> dict[str, torch.Tensor]:
    """Observations as one batch of tensors (the student's input)."""
    return {k: torch.as_tensor(np.stack([o[k] for o in observations]), dtype=torch.float32) for k in observations[0]}


def gait_targets(gait: ModuleGait, asm: Assembly) -> dict[str, np.ndarray]:
    """What the student regresses onto, per module slot (``SLOTS``, zeros past the assembly): ``amplitude``
    (clipped into the search box), ``phase`` as ``(cos, sin)`` of the phase relative to the base module's,
    ``present`` (1 for the assembly's modules), and ``log_frequency`` (clipped into the box)."""
    n = asm.n_modules
    relative = np.asarray(gait.phases) - gait.phases[asm.base]  # a common shift is a time shift: remove it
    amplitude, phase, present = np.zeros(SLOTS), np.zeros((SLOTS, 2)), np.zeros(SLOTS)
    amplitude[:n] = np.clip(gait.amplitudes, *AMPLITUDE)
    phase[:n] = np.stack([np.cos(relative), np.sin(relative)], -1)
    present[:n] = 1.0
    log_frequency = np.log(np.clip(gait.frequency, *FREQUENCY))
    return {"amplitude": amplitude, "phase": phase, "present": present, "log_frequency": np.array(log_frequency)}


class GaitOutput(NamedTuple):
    """The student's gaits for a batch of ``B`` assemblies (``M`` module slots)."""

    amplitude: torch.Tensor  #: ``(B, M)`` [rad], in the search box
    phase: torch.Tensor  #: ``(B, M, 2)`` unit ``(cos, sin)`` of the phase relative to the base; ``(1, 0)`` at the base
    log_frequency: torch.Tensor  #: ``(B,)`` ``log f`` [log Hz], in the search box


def _into(z: torch.Tensor, box: tuple[float, float]) -> torch.Tensor:
    return box[0] + (box[1] - box[0]) * torch.sigmoid(z)


class GaitStudent(nn.Module):
    """Assembly → per-module gait: module tokens, a Tree Transformer, a per-module and a pooled head."""

    def __init__(self, d_model: int = 64, layers: int = 2, heads: int = 4, ff: int = 128) -> None:
        super().__init__()
        self.config = {"d_model": d_model, "layers": layers, "heads": heads, "ff": ff}
        space = observation_space(SLOTS, SLOTS, LocomotionEnv.base_dim, LocomotionEnv.task_dim, "dict")
        self.tokens = ModuleTokens(space)
        self.tokens.eval()  # its standardisation is set by calibrate(), not by each training batch
        self.encoder = TreeTransformer(self.tokens.features_dim, d_model, layers, heads, ff)
        self.module_head = nn.Sequential(nn.Linear(d_model, d_model), nn.ReLU(), nn.Linear(d_model, 3))
        self.frequency_head = nn.Sequential(nn.Linear(d_model + 1, d_model), nn.ReLU(), nn.Linear(d_model, 1))

    def train(self, mode: bool = True) -> GaitStudent:
        """As ``nn.Module.train``; the token standardisation stays fixed (no other layer changes by mode)."""
        super().train(mode)
        self.tokens.eval()
        return self

    @torch.no_grad()
    def calibrate(self, obs: dict[str, torch.Tensor]) -> None:
        """Standardise the token features by the statistics of ``obs`` (the training assemblies, once,
        before training: a library's inputs do not change)."""
        self.tokens.train()
        self.tokens(obs)
        self.tokens.eval()

    def forward(self, obs: dict[str, torch.Tensor]) -> GaitOutput:
        t = self.tokens(obs)
        h = self.encoder(t)  # (B, M, d_model), one row per module slot: the gait's module order
        out = self.module_head(h)
        phase = nn.functional.normalize(out[..., 1:], dim=-1)
        base = t.present & (t.depth == 0)  # the phase reference
        phase = torch.where(base[..., None], torch.tensor([1.0, 0.0]), phase)
        w = t.present[..., None].float()
        count = w.sum(1)  # (B, 1): a mean of tokens alone does not tell the assembly's size
        pooled = torch.cat([(h * w).sum(1) / count.clamp(min=1.0), count / SLOTS], -1)
        return GaitOutput(_into(out[..., 0], AMPLITUDE), phase, _into(self.frequency_head(pooled)[:, 0], LOG_FREQUENCY))

    @torch.no_grad()
    def gait_for(self, asm: Assembly) -> ModuleGait:
        """The student's gait for ``asm`` (what makes it a :class:`~m2r_gym.control.cpg.GaitSource`): module
        ``m``'s values from module slot ``m`` (the env gives each joint its module's wave); phases in (−π, π],
        the base's 0; the gait search's 1 s ramp."""
        out = self(stack([observation_of(asm)]))
        n = asm.n_modules
        cos, sin = out.phase[0, :n].double().unbind(-1)
        return ModuleGait(frequency=float(torch.exp(out.log_frequency[0])),
                          amplitudes=tuple(out.amplitude[0, :n].tolist()),
                          phases=tuple(torch.atan2(sin, cos).tolist()))  # fmt: skip

    def save(self, folder: str | Path, run: dict[str, Any] | None = None) -> None:
        """``model.pt`` (the state dict) and ``run.json`` (``algo``, the constructor's ``student`` config and
        ``run``'s entries) in ``folder``."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        torch.save(self.state_dict(), folder / "model.pt")
        doc = {"algo": ALGO, "student": self.config, **(run or {})}
        (folder / "run.json").write_text(json.dumps(doc, indent=2) + "\n")

    @classmethod
    def load(cls, folder: str | Path) -> GaitStudent:
        """The student saved in ``folder`` by :meth:`save` (a path, or the name of a shipped agent under
        ``m2r_gym/agents/``), in evaluation mode."""
        folder = Path(folder)
        if not folder.exists() and (SHIPPED / folder).is_dir():
            folder = SHIPPED / folder
        if not (folder / "run.json").is_file():
            raise FileNotFoundError(f"{folder}: no gait student here (baselines/distill.py --out {folder} makes one)")
        run = json.loads((folder / "run.json").read_text())
        if run.get("algo") != ALGO:
            raise ValueError(f"{folder}: run.json's algo is {run.get('algo')!r}, not a gait student ({ALGO!r})")
        student = cls(**run["student"])
        student.load_state_dict(torch.load(folder / "model.pt", weights_only=True))
        return student.eval()
