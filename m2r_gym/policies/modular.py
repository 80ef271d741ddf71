"""``ModularPolicy``: an SB3 actor-critic whose weights follow the assembly's tree and run on any size.

    python baselines/train.py --conf-file configs/ppo_transformer.yml      # policy: m2r_gym.policies.ModularPolicy

The observation becomes one token per module (:mod:`m2r_gym.policies.tokens`); an encoder
(:mod:`m2r_gym.policies.encoders`: ``"transformer"`` or ``"gnn"``) mixes them; a head shared by every
joint reads its module's token and emits that joint's action, so the policy has one action per joint
slot for any number of slots; the critic pools the present tokens. Actor and critic have their own
encoders (as SB3's MLP policies have their own networks). The action noise is one learned standard
deviation per action kind (a residual torque, and a friction feed-forward when the env has one), shared
by all joints.

:meth:`ModularPolicy.predict` accepts observations of any slot count (SB3's checks the training
spaces' shapes), so an agent trained on 2–6 modules acts on 10.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn

from m2r_gym.policies.encoders import ENCODERS
from m2r_gym.policies.tokens import ModuleTokens, Tokens


class JointGaussian(DiagGaussianDistribution):
    """A diagonal Gaussian over ``k`` action kinds × any number of joints, laid out as the envs' actions
    (all joints' first kind, then all joints' second kind); one log-std per kind."""

    def proba_distribution(self, mean_actions: torch.Tensor, log_std: torch.Tensor) -> JointGaussian:
        b, d, k = mean_actions.shape  # (batch, joint slots, kinds)
        mean = mean_actions.transpose(1, 2).reshape(b, k * d)
        return super().proba_distribution(mean, log_std.repeat_interleave(d))


class ModularTrunks(nn.Module):
    """The actor's and the critic's encoders; latents the SB3 heads read: per joint slot for the actor,
    the mean of the present tokens for the critic."""

    def __init__(self, n_features: int, architecture: str, encoder_kwargs: dict[str, Any]) -> None:
        super().__init__()
        self.actor = ENCODERS[architecture](n_features, **encoder_kwargs)
        self.critic = ENCODERS[architecture](n_features, **encoder_kwargs)
        self.latent_dim_pi = self.latent_dim_vf = self.actor.out.normalized_shape[0]

    def forward(self, t: Tokens) -> tuple[torch.Tensor, torch.Tensor]:
        return self.forward_actor(t), self.forward_critic(t)

    def forward_actor(self, t: Tokens) -> torch.Tensor:
        h = self.actor(t)
        per_joint = torch.gather(h, 1, t.joint_module[..., None].expand(-1, -1, h.shape[-1]))
        return per_joint * t.joint_mask[..., None]

    def forward_critic(self, t: Tokens) -> torch.Tensor:
        h, w = self.critic(t), t.present[..., None].float()
        return (h * w).sum(1) / w.sum(1).clamp(min=1.0)


class ModularPolicy(ActorCriticPolicy):
    """Morphology-aware actor-critic for m2r_gym's Dict observations (PPO, A2C; ``policy_kwargs``):

    ================= ================= ====================================================================
    argument          default           meaning
    ================= ================= ====================================================================
    ``architecture``  ``"transformer"`` ``"transformer"`` (attention with tree-distance biases) or ``"gnn"``
    ``d_model``       ``64``            token width
    ``layers``        2 / 3             encoder layers (Transformer / message passing)
    ``heads``         ``4``             attention heads (Transformer)
    ``ff``            128 / 64          hidden width of each layer's feed-forward (Transformer / GNN)
    ``log_std_init``  ``-1.5``          initial log standard deviation of the action noise
    ================= ================= ====================================================================

    Other ``ActorCriticPolicy`` options pass through (``ortho_init`` defaults to ``False``: the encoders
    keep PyTorch's initialisation). ``baselines/train.py`` zeroes the shared action head of a residual
    agent, so step 0 is the analytic baseline.
    """

    any_size = True  #: acts on any number of joint and module slots (m2r_gym.learning.agent.Agent reads it)

    def __init__(
        self,
        observation_space: gym.spaces.Dict,
        action_space: gym.spaces.Box,
        lr_schedule,
        architecture: str = "transformer",
        d_model: int = 64,
        layers: int | None = None,
        heads: int = 4,
        ff: int | None = None,
        log_std_init: float = -1.5,
        ortho_init: bool = False,
        **kwargs: Any,
    ) -> None:
        if not isinstance(observation_space, gym.spaces.Dict) or "mask" not in observation_space.spaces:
            raise ValueError("observation: ModularPolicy needs an m2r_gym env with obs_mode='dict'")
        n_joints = observation_space["mask"].shape[0]
        if action_space.shape[0] % n_joints:
            raise ValueError(f"action: {action_space.shape[0]} actions are not a whole number per joint "
                             f"({n_joints} joint slots)")  # fmt: skip
        if architecture not in ENCODERS:
            raise ValueError(f"architecture: expected one of {tuple(ENCODERS)}, got {architecture!r}")
        self.kinds = action_space.shape[0] // n_joints
        self.architecture, self.heads = architecture, heads
        transformer = architecture == "transformer"
        self.encoder_kwargs = {
            "d_model": d_model,
            "layers": layers or (2 if transformer else 3),
            "ff": ff or (128 if transformer else 64),
        } | ({"heads": heads} if transformer else {})
        super().__init__(observation_space, action_space, lr_schedule, log_std_init=log_std_init,
                         ortho_init=ortho_init, features_extractor_class=ModuleTokens, **kwargs)  # fmt: skip

    def _build(self, lr_schedule) -> None:
        self.action_dist = JointGaussian(self.kinds)  # the head emits `kinds` values per joint
        super()._build(lr_schedule)

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = ModularTrunks(self.features_dim, self.architecture, self.encoder_kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        del data["features_extractor_class"]  # always ModuleTokens
        return data | self.encoder_kwargs | {"architecture": self.architecture, "heads": self.heads}

    def obs_to_tensor(self, observation: dict[str, np.ndarray]) -> tuple[dict[str, torch.Tensor], bool]:
        """Any slot count: only the number of dimensions tells a batch from one observation."""
        if not isinstance(observation, dict):
            raise ValueError("observation: ModularPolicy needs m2r_gym's dict observation (obs_mode='dict')")
        vectorized = np.ndim(observation["mask"]) == 2
        batch = (lambda v: v) if vectorized else (lambda v: v[None])
        tensors = {k: torch.as_tensor(batch(np.asarray(v, np.float32)), device=self.device)
                   for k, v in observation.items() if k in self.observation_space.spaces}  # fmt: skip
        return tensors, vectorized

    def _predict(self, observation: dict[str, torch.Tensor], deterministic: bool = False) -> torch.Tensor:
        if not deterministic:
            return super()._predict(observation, deterministic)
        mean = self.action_net(self.mlp_extractor.forward_actor(self.extract_features(observation)))
        return mean.transpose(1, 2).reshape(mean.shape[0], -1)  # the distribution's mode, without building it

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = False):
        """Actions for observations of any assembly size: ``(kinds · joint slots,)`` each, clipped to ±1."""
        if self.training:
            self.set_training_mode(False)
        obs, vectorized = self.obs_to_tensor(observation)
        with torch.no_grad():
            actions = self._predict(obs, deterministic=deterministic).cpu().numpy()
        actions = np.clip(actions, self.action_space.low.min(), self.action_space.high.max())
        return (actions if vectorized else actions[0]), state
