"""Automatically generated equations of motion ``M(q) q̈ + C(q, q̇) q̇ + G(q) = τ`` (docs/dynamics.md).

dyn = m2r_gym.dynamics.generate(asm)          # once per assembly (about a millisecond)
M, C, G = dyn.terms(q, qd)                    # compiled kernels, microseconds per call
"""

from m2r_gym.dynamics.m2rbot import GeneratedDynamics, Link, generate
from m2r_gym.dynamics.tree import RigidBodyTree

__all__ = ["GeneratedDynamics", "Link", "RigidBodyTree", "generate"]
