"""An m2r_gym observation as one token per module: what the morphology-aware policies read.

Each present module slot becomes a token of its parent-edge way (one-hot), reversed and locked flags,
its joint's features (zeros for a locked module) and the robot's global features (``task``, ``base``),
with its depth in the tree and its parent (:func:`tree_distance` turns the parents into hop counts).
Nothing in a token depends on the module's slot index or on how many slots the spaces have, so the same
weights read any assembly size, and relabelling an assembly's modules relabels its tokens.

Joint and global features are standardised by running statistics kept in the policy (per feature,
shared by all tokens), not by ``VecNormalize``'s per-slot statistics, which do not exist for slots a
training run never filled.
"""

from __future__ import annotations

from typing import NamedTuple

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from m2r_gym.envs.observation import JOINT_FEATURES
from m2r_gym.robot.ways import N_WAYS

MAX_TREE_DISTANCE = 16  #: depths and tree distances beyond this share the last embedding
# morphology columns (m2r_gym.envs.sim.encode_morphology)
_REVERSED, _PARENT, _DEPTH, _LOCKED, _PRESENT = range(N_WAYS, N_WAYS + 5)
MODULE_FEATURES = N_WAYS + 2  # way one-hot, reversed, locked
CLIP = 10.0  # standardised features are clipped to ±CLIP, as VecNormalize does


class Tokens(NamedTuple):
    """A batch of assemblies as module tokens (``B`` assemblies, ``M`` module slots, ``D`` joint slots)."""

    features: torch.Tensor  #: ``(B, M, F)`` per-module inputs
    present: torch.Tensor  #: ``(B, M)`` bool: the slot holds a module
    depth: torch.Tensor  #: ``(B, M)`` long: depth in the tree (clipped)
    children: torch.Tensor  #: ``(B, M, M)`` float: ``[b, p, c] = 1`` when module ``c``'s parent is ``p``
    joint_module: torch.Tensor  #: ``(B, D)`` long: the module slot of each joint slot (0 for padding)
    joint_mask: torch.Tensor  #: ``(B, D)`` float: 1 for the assembly's joints


class RunningNorm(nn.Module):
    """Running mean and variance of features (Chan's parallel update), updated in training mode only."""

    def __init__(self, n: int) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(n))
        self.register_buffer("var", torch.ones(n))
        self.register_buffer("count", torch.tensor(1e-4))

    def forward(self, x: torch.Tensor, weight: torch.Tensor | None = None) -> torch.Tensor:
        """``x`` (``(..., n)``) standardised; rows with ``weight`` 0 (padding) do not enter the statistics."""
        if self.training:
            with torch.no_grad():
                rows = x.reshape(-1, x.shape[-1])
                if weight is not None:
                    rows = rows[weight.reshape(-1) > 0]
                if rows.shape[0] > 0:
                    n, mean, var = rows.shape[0], rows.mean(0), rows.var(0, unbiased=False)
                    total = self.count + n
                    delta = mean - self.mean
                    self.var.copy_((self.var * self.count + var * n + delta**2 * self.count * n / total) / total)
                    self.mean.add_(delta * n / total)
                    self.count.copy_(total)
        return ((x - self.mean) / torch.sqrt(self.var + 1e-8)).clamp(-CLIP, CLIP)


class ModuleTokens(BaseFeaturesExtractor):
    """SB3 features extractor: a Dict observation of an m2r_gym env → :class:`Tokens` (any slot count)."""

    def __init__(self, observation_space: gym.spaces.Dict) -> None:
        spaces = observation_space.spaces
        missing = {"joints", "mask", "joint_module", "morphology"} - set(spaces)
        if missing:
            raise ValueError(f"observation: ModularPolicy needs m2r_gym's dict observation, missing {sorted(missing)}")
        self.global_keys = tuple(k for k in ("base", "task") if k in spaces)
        n_global = sum(spaces[k].shape[0] for k in self.global_keys)
        super().__init__(observation_space, MODULE_FEATURES + JOINT_FEATURES + n_global)
        self.joint_norm = RunningNorm(JOINT_FEATURES)
        self.global_norm = RunningNorm(n_global) if n_global else None

    def forward(self, obs: dict[str, torch.Tensor]) -> Tokens:
        morph, mask = obs["morphology"], obs["mask"]
        b, m = morph.shape[:2]
        present = morph[..., _PRESENT] > 0.5
        scale = max(m - 1, 1)  # slots and depths are stored divided by (module slots − 1)
        depth = torch.round(morph[..., _DEPTH] * scale).long().clamp(0, MAX_TREE_DISTANCE)
        has_parent = morph[..., :N_WAYS].sum(-1) > 0.5
        parent = torch.round(morph[..., _PARENT] * scale).long().clamp(0, m - 1)
        children = torch.zeros(b, m, m, device=morph.device)
        children.scatter_(1, parent[:, None, :], has_parent[:, None, :].float())  # [b, parent[c], c] = 1

        joint_module = obs["joint_module"].round().long().clamp(min=0)
        joints = self.joint_norm(obs["joints"], mask) * mask[..., None]
        per_module = torch.zeros(b, m, JOINT_FEATURES, device=morph.device)
        per_module.scatter_add_(1, joint_module[..., None].expand(-1, -1, JOINT_FEATURES), joints)
        parts = [morph[..., :N_WAYS], morph[..., _REVERSED : _REVERSED + 1], morph[..., _LOCKED : _LOCKED + 1],
                 per_module]  # fmt: skip
        if self.global_norm is not None:
            g = self.global_norm(torch.cat([obs[k] for k in self.global_keys], -1))
            parts.append(g[:, None, :].expand(-1, m, -1))
        features = torch.cat(parts, -1) * present[..., None]
        return Tokens(features, present, depth, children, joint_module, mask)


def tree_distance(children: torch.Tensor, present: torch.Tensor) -> torch.Tensor:
    """``(B, M, M)`` hop counts between modules along the tree, clipped to :data:`MAX_TREE_DISTANCE`
    (also between a module and a padding slot)."""
    b, m, _ = children.shape
    edges = (children + children.transpose(1, 2)) > 0
    reached = torch.eye(m, dtype=torch.bool, device=children.device).expand(b, m, m) & present[:, :, None]
    distance = torch.full((b, m, m), MAX_TREE_DISTANCE, dtype=torch.long, device=children.device)
    distance[reached] = 0
    for hops in range(1, min(m, MAX_TREE_DISTANCE)):
        grown = reached | (torch.bmm(reached.float(), edges.float()) > 0)
        new = grown & ~reached
        if not new.any():  # every module reached: the tree's diameter is below hops
            break
        distance[new] = hops
        reached = grown
    return distance
