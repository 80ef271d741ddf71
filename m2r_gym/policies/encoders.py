"""Two encoders of module tokens with one interface, ``Tokens → (B, M, d_model)``, so that the two
architectures can be compared on equal terms:

- :class:`TreeTransformer` — every module attends to every module, with a learned bias per head and
  tree distance (Graphormer's spatial encoding) and a learned depth embedding (MetaMorph-style tokens).
- :class:`TreeMessagePassing` — messages only along the tree's edges, bottom-up and top-down in each
  layer (SMP / NerveNet-style); information travels one edge per layer.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from m2r_gym.policies.tokens import MAX_TREE_DISTANCE, Tokens, tree_distance


class TreeTransformer(nn.Module):
    """A pre-norm Transformer encoder over module tokens with tree-distance attention biases."""

    def __init__(self, n_features: int, d_model: int = 64, layers: int = 2, heads: int = 4, ff: int = 128) -> None:
        super().__init__()
        if d_model % heads:
            raise ValueError(f"d_model: {d_model} is not a multiple of heads ({heads})")
        self.embed = nn.Linear(n_features, d_model)
        self.depth = nn.Embedding(MAX_TREE_DISTANCE + 1, d_model)
        self.bias = nn.Embedding(MAX_TREE_DISTANCE + 1, heads)
        self.layers = nn.ModuleList(_AttentionLayer(d_model, heads, ff) for _ in range(layers))
        self.out = nn.LayerNorm(d_model)

    def forward(self, t: Tokens) -> torch.Tensor:
        h = self.embed(t.features) + self.depth(t.depth)
        bias = self.bias(tree_distance(t.children, t.present)).permute(0, 3, 1, 2)  # (B, heads, M, M)
        bias = bias.masked_fill(~t.present[:, None, None, :], float("-inf"))  # padding is never attended to
        for layer in self.layers:
            h = layer(h, bias)
        return self.out(h)


class _AttentionLayer(nn.Module):
    """``h + MHA(LN(h), bias)``, then ``h + FF(LN(h))``: a pre-norm encoder layer with an additive
    attention bias (PyTorch's ``TransformerEncoderLayer`` fast path returns NaN with such masks)."""

    def __init__(self, d_model: int, heads: int, ff: int) -> None:
        super().__init__()
        self.heads = heads
        self.norm1, self.norm2 = nn.LayerNorm(d_model), nn.LayerNorm(d_model)
        self.qkv, self.proj = nn.Linear(d_model, 3 * d_model), nn.Linear(d_model, d_model)
        self.ff = nn.Sequential(nn.Linear(d_model, ff), nn.ReLU(), nn.Linear(ff, d_model))

    def forward(self, h: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
        b, m, d = h.shape
        q, k, v = self.qkv(self.norm1(h)).reshape(b, m, 3, self.heads, d // self.heads).permute(2, 0, 3, 1, 4)
        attended = F.scaled_dot_product_attention(q, k, v, attn_mask=bias)  # (B, heads, M, d/heads)
        h = h + self.proj(attended.transpose(1, 2).reshape(b, m, d))
        return h + self.ff(self.norm2(h))


class TreeMessagePassing(nn.Module):
    """Residual message-passing layers along the tree: each module updates from itself, the sum of its
    children's messages and its parent's message (separate weights up and down the tree)."""

    def __init__(self, n_features: int, d_model: int = 64, layers: int = 3, ff: int = 64) -> None:
        super().__init__()
        self.embed = nn.Linear(n_features, d_model)
        self.depth = nn.Embedding(MAX_TREE_DISTANCE + 1, d_model)
        self.up = nn.ModuleList(nn.Linear(d_model, d_model) for _ in range(layers))
        self.down = nn.ModuleList(nn.Linear(d_model, d_model) for _ in range(layers))
        self.update = nn.ModuleList(
            nn.Sequential(nn.LayerNorm(3 * d_model), nn.Linear(3 * d_model, ff), nn.ReLU(), nn.Linear(ff, d_model))
            for _ in range(layers)
        )
        self.out = nn.LayerNorm(d_model)

    def forward(self, t: Tokens) -> torch.Tensor:
        h = self.embed(t.features) + self.depth(t.depth)
        keep = t.present[..., None].float()
        for up, down, update in zip(self.up, self.down, self.update, strict=True):
            from_children = torch.bmm(t.children, up(h))  # row p: Σ over p's children
            from_parent = torch.bmm(t.children.transpose(1, 2), down(h))  # row c: its parent's message
            h = (h + update(torch.cat([h, from_children, from_parent], -1))) * keep
        return self.out(h)


ENCODERS = {"transformer": TreeTransformer, "gnn": TreeMessagePassing}
