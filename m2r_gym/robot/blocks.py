"""The block tree of an assembly: ``2n`` rigid U-blocks joined by joints and mates (docs/assemblies.md).

Both the MuJoCo model and the generated equations of motion are built from this one tree, so they
cannot disagree on structure: block ``Ua_base`` is the root (welded to the world or carrying the free
joint); joint edges join ``Ua_i–Ub_i``; mate edges join ``Ub_i–Ua_j`` with the constant ``M_k·P_kp``.
"""

from __future__ import annotations

from collections import deque
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.lie import inv_T
from m2r_gym.robot.ways import mate_transform


class Block(NamedTuple):
    """One rigid block and how it hangs from its parent block."""

    module: int
    side: str  #: ``"a"`` (outer block, frame ``{m}``) or ``"b"`` (inner block, carries C1)
    parent: int  #: index of the parent block in the tree, ``-1`` for the root
    pose: np.ndarray  #: 4×4 pose in the parent block's frame at ``q = 0``
    joint_sign: int  #: ``+1``/``-1``: an actuated joint about ``±y`` joins it to its parent; ``0``: rigid

    @property
    def name(self) -> str:
        """MuJoCo body name, ``m{i}_a`` or ``m{i}_b``."""
        return f"m{self.module}_{self.side}"


@lru_cache(maxsize=256)
def block_tree(asm: Assembly, d: float) -> tuple[Block, ...]:
    """Blocks in breadth-first order from ``Ua`` of the base module.

    Crossing a joint from ``Ua`` to ``Ub`` gives the screw ``+S``; crossing it from ``Ub`` to ``Ua``
    gives ``-S``, so ``q_i`` always means "``Ub_i`` relative to ``Ua_i`` about ``+y``". Locked joints
    are rigid (sign 0). Cached per assembly (model, dynamics and plant all ask for it); treat as read-only.
    """
    out: list[Block] = [Block(asm.base, "a", -1, np.eye(4), 0)]
    index = {(asm.base, "a"): 0}
    queue = deque([0])
    while queue:
        b = queue.popleft()
        blk = out[b]
        m = blk.module
        other = "b" if blk.side == "a" else "a"
        neighbours = [((m, other), np.eye(4), 0 if m in asm.locked else (1 if blk.side == "a" else -1))]
        for e in asm.edges:
            if blk.side == "b" and e.src == m:
                neighbours.append(((e.dst, "a"), mate_transform(e.way, d), 0))
            elif blk.side == "a" and e.dst == m:
                neighbours.append(((e.src, "b"), inv_T(mate_transform(e.way, d)), 0))
        for key, pose, sign in neighbours:
            if key not in index:
                index[key] = len(out)
                out.append(Block(key[0], key[1], b, pose, sign))
                queue.append(index[key])
    return tuple(out)
