"""Prototypes outside the stable API: the batched MuJoCo Warp simulation (docs/warp.md)."""
