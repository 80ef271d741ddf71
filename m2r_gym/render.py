"""Offscreen pictures of assemblies (set ``MUJOCO_GL=egl`` on a machine without a screen)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from m2r_gym.assembly import Assembly
from m2r_gym.model import build_mjspec, joint_modules
from m2r_gym.params import ModuleParams, default_params


def add_backdrop(spec: mujoco.MjSpec) -> None:
    """A gradient sky, for pictures (kept out of the simulation models to keep compiling cheap)."""
    spec.add_texture(
        name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.85, 0.9, 0.95], rgb2=[0.35, 0.45, 0.55], width=64, height=64,
    )  # fmt: skip


def frame_camera(model: mujoco.MjModel, data: mujoco.MjData, cam: mujoco.MjvCamera) -> None:
    """Point a free camera at the bodies' bounding box, far enough to see all of it."""
    pts = data.xpos[1:]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (lo + hi) / 2
    cam.distance = 1.1 * float(np.linalg.norm(hi - lo)) + 0.35
    cam.azimuth, cam.elevation = 135.0, -30.0


def render_assembly(
    asm: Assembly,
    q: np.ndarray | None = None,
    width: int = 480,
    height: int = 360,
    params: ModuleParams | None = None,
) -> np.ndarray:
    """An ``(height, width, 3)`` uint8 picture of the assembly at module angles ``q`` (default zeros)."""
    if width < 1 or height < 1:
        raise ValueError(f"width, height: expected positive sizes, got {width}x{height}")
    p = default_params() if params is None else params
    spec = build_mjspec(asm, p)
    add_backdrop(spec)
    model = spec.compile()
    model.vis.global_.offwidth = max(width, model.vis.global_.offwidth)
    model.vis.global_.offheight = max(height, model.vis.global_.offheight)
    data = mujoco.MjData(model)
    if q is not None:
        q = np.asarray(q, dtype=float)
        if q.shape != (asm.n_modules,):
            raise ValueError(f"q: expected shape ({asm.n_modules},), one angle per module, got {q.shape}")
        data.qpos[:] = q[joint_modules(model)]
    mujoco.mj_forward(model, data)
    cam = mujoco.MjvCamera()
    frame_camera(model, data, cam)
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        renderer.update_scene(data, camera=cam)
        return renderer.render().copy()


def save_png(image: np.ndarray, path: str | Path) -> Path:
    """Write an RGB image as PNG."""
    import imageio.v3 as iio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, image)
    return path


def contact_sheet(images: list[np.ndarray], columns: int = 3) -> np.ndarray:
    """Tile equally sized images into a grid (white where the grid is not full)."""
    h, w, c = images[0].shape
    rows = -(-len(images) // columns)
    sheet = np.full((rows * h, columns * w, c), 255, dtype=np.uint8)
    for i, img in enumerate(images):
        r, col = divmod(i, columns)
        sheet[r * h : (r + 1) * h, col * w : (col + 1) * w] = img
    return sheet
