"""Morphology-aware policies for SB3 (PyTorch): one token per module, weights shared across modules, any
assembly size. ``policy: m2r_gym.policies.ModularPolicy`` in a zoo config selects one (docs/policies.md)."""

from m2r_gym.policies.encoders import ENCODERS, TreeMessagePassing, TreeTransformer
from m2r_gym.policies.modular import ModularPolicy
from m2r_gym.policies.tokens import ModuleTokens, Tokens

__all__ = [
    "ENCODERS",
    "ModularPolicy",
    "ModuleTokens",
    "Tokens",
    "TreeMessagePassing",
    "TreeTransformer",
]
