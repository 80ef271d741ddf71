"""Pictures of assemblies that explain them, offscreen frames and the MuJoCo viewer.

Every picture (``m2r show``, ``m2r demo``, ``m2r video``, an env's ``render()``) draws the same scene:
the modules in the model's colours, each module's index as a label, the base module in a gold wire box,
the connector faces marked (active ``C1`` red, passive ``C2``–``C4`` white) and a checker floor of
``2d`` = 10 cm squares. A fixed-base model has no floor in its physics: its floor is drawn just below
the lowest point the assembly can reach, so no module ever passes through it. A free base stands on
the model's own floor.

Offscreen frames use MuJoCo's OpenGL backend (``MUJOCO_GL``, read when ``mujoco`` is imported) where it is
set; where it is not, on a Linux without a display, :func:`offscreen_renderer` picks EGL for that renderer
(:func:`needs_egl`). Nothing changes ``MUJOCO_GL`` itself.
"""

from __future__ import annotations

import json
import os
import sys
import textwrap
import threading
from pathlib import Path

import mujoco
import numpy as np

from m2r_gym.robot.assembly import Assembly
from m2r_gym.robot.params import ModuleParams, default_params
from m2r_gym.sim.model import build_mjspec, joint_modules
from m2r_gym.util.errors import UserError

ACTIVE_RGBA = (0.85, 0.1, 0.1, 1.0)  #: the mark of a module's active connector ``C1`` (on ``Ub``)
PASSIVE_RGBA = (0.95, 0.95, 0.95, 1.0)  #: the marks of its passive connectors ``C2``–``C4`` (on ``Ua``)
BASE_RGBA = (1.0, 0.8, 0.0, 1.0)  #: the wire box around the base module
TARGET_RGBA = (0.8, 0.1, 0.8, 0.6)  #: task markers (e.g. a target point) passed to :meth:`FrameRenderer.render`
FLOOR_RGBA = ((0.85, 0.85, 0.85, 1.0), (0.65, 0.65, 0.65, 1.0))  #: light, dark squares (the free base's floor)
FLOOR_SQUARE = 0.1  #: [m] checker square: the lattice spacing ``2d``
DISPLAY_ANGLE = 0.5  #: [rad] the joint angle of the pictures' pose (:func:`display_pose`)
_FLOOR_HALF_MAX = 2.0  # [m] largest half-size of the drawn checker (about 1600 squares)
_GL_SWAP = threading.Lock()  # one renderer at a time borrows MuJoCo's context class (offscreen_renderer)


def has_display() -> bool:
    """Whether a window could open: not Linux, or a Linux with ``DISPLAY`` or ``WAYLAND_DISPLAY`` set."""
    return not sys.platform.startswith("linux") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def needs_egl() -> bool:
    """Whether offscreen frames need EGL chosen for them: ``MUJOCO_GL`` is unset and there is no display (MuJoCo's
    default backend there, GLFW, needs one)."""
    return not os.environ.get("MUJOCO_GL") and not has_display()


def offscreen_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """``mujoco.Renderer(model, height, width)`` in MuJoCo's own GL backend, or in EGL where :func:`needs_egl`:
    that renderer's context only (importing ``mujoco.egl`` sets ``PYOPENGL_PLATFORM=egl`` where it is unset,
    as PyOpenGL needs). A missing EGL is a one-line :class:`UserError` naming ``MUJOCO_GL``."""
    if not needs_egl():
        return mujoco.Renderer(model, height=height, width=width)
    try:
        from mujoco.egl import GLContext
    except ImportError as err:
        raise UserError(f"offscreen frames on a Linux without a display need EGL, which did not load ({err}); "
                        "set MUJOCO_GL (egl or osmesa) before Python starts") from None  # fmt: skip
    gl = sys.modules[mujoco.Renderer.__module__].gl_context  # the module whose GLContext the renderer makes
    with _GL_SWAP:
        default, gl.GLContext = gl.GLContext, GLContext
        try:
            return mujoco.Renderer(model, height=height, width=width)
        finally:
            gl.GLContext = default


def frame_camera(model: mujoco.MjModel, data: mujoco.MjData, cam: mujoco.MjvCamera) -> None:
    """Point a free camera at the bodies' bounding box, far enough to see all of it."""
    pts = data.xpos[1:]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (lo + hi) / 2
    cam.distance = 1.1 * float(np.linalg.norm(hi - lo)) + 0.35
    cam.azimuth, cam.elevation = 135.0, -30.0


def reach(model: mujoco.MjModel) -> float:
    """[m] A bound on how far from the world origin any geom of the model gets, in any pose of its joints.

    Hinges turn about their body's origin, so a body's origin stays within the sum of the body offsets
    along its path from the world, and each geom within its offset plus its bounding sphere (``geom_rbound``).
    """
    chain = np.zeros(model.nbody)
    for b in range(1, model.nbody):  # parents come before children in MuJoCo's body order
        chain[b] = chain[model.body_parentid[b]] + float(np.linalg.norm(model.body_pos[b]))
    far = chain[model.geom_bodyid] + np.linalg.norm(model.geom_pos, axis=1) + model.geom_rbound
    return float(far.max())


def _add_geom(scene: mujoco.MjvScene, kind: mujoco.mjtGeom, size, pos, mat=None, rgba=(1.0, 1.0, 1.0, 1.0),
              label: str = "") -> None:  # fmt: skip
    """Append one decoration to ``scene`` (skipped when the scene is full, as MuJoCo's own geoms are)."""
    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mat = np.eye(3) if mat is None else mat
    mujoco.mjv_initGeom(g, kind, np.asarray(size, float), np.asarray(pos, float),
                        np.asarray(mat, float).ravel(), np.asarray(rgba, np.float32))  # fmt: skip
    g.category = mujoco.mjtCatBit.mjCAT_DECOR
    g.label = label
    scene.ngeom += 1


def _has_floor(model: mujoco.MjModel) -> bool:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor") >= 0


def _add_floor(scene: mujoco.MjvScene, model: mujoco.MjModel) -> None:
    """A checker floor under a fixed base: 1 mm below :func:`reach`, centred on the origin."""
    r = reach(model)
    z = -r - 1e-3
    half = min(FLOOR_SQUARE * np.ceil(r / FLOOR_SQUARE + 1), _FLOOR_HALF_MAX)
    _add_geom(scene, mujoco.mjtGeom.mjGEOM_PLANE, (100 * half, 100 * half, FLOOR_SQUARE), (0, 0, z),
              rgba=FLOOR_RGBA[0])  # fmt: skip
    n = round(2 * half / FLOOR_SQUARE)
    s = FLOOR_SQUARE / 2
    for i in range(n):
        for j in range(n):
            if (i + j) % 2:
                pos = (-half + (2 * i + 1) * s, -half + (2 * j + 1) * s, z + 2e-4)
                _add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, (s, s, 1e-4), pos, rgba=FLOOR_RGBA[1])


def decorate(scene: mujoco.MjvScene, model: mujoco.MjModel, data: mujoco.MjData, markers=()) -> None:
    """Add the pictures' explanations to a scene after ``mjv_updateScene`` (or into a viewer's ``user_scn``).

    One label per module (its index, ``"0 base"`` for the base), a gold wire box around the base's
    ``Ua``, a disc on every connector face (``ACTIVE_RGBA`` for ``C1``, ``PASSIVE_RGBA`` for
    ``C2``–``C4``), a checker floor for a fixed base, and a sphere (``TARGET_RGBA``) at each point of
    ``markers`` (world coordinates). The model is one of :func:`~m2r_gym.sim.model.build_mjspec`'s: modules
    are found by their body and site names.
    """
    if not _has_floor(model):
        _add_floor(scene, model)
    base = model.body(1)  # the root block: Ua of the base module
    d = float(np.abs(model.site_pos).max())  # connector sites sit on the faces, at d from the shaft
    _add_geom(scene, mujoco.mjtGeom.mjGEOM_LINEBOX, (1.05 * d,) * 3, data.xpos[1], data.xmat[1].reshape(3, 3),
              BASE_RGBA)  # fmt: skip
    for b in range(1, model.nbody):
        name = model.body(b).name
        if name.endswith("_a"):
            module = name[1:-2]
            text = f"{module} base" if b == base.id else module
            _add_geom(scene, mujoco.mjtGeom.mjGEOM_LABEL, (0.01,) * 3, data.xpos[b], label=text)
    for s in range(model.nsite):
        name = model.site(s).name  # m{i}_c{k}
        if "_c" not in name:
            continue
        rgba = ACTIVE_RGBA if name.endswith("_c1") else PASSIVE_RGBA
        mat = data.site_xmat[s].reshape(3, 3)  # z: the face's outward normal
        _add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, (0.35 * d, 5e-4, 0), data.site_xpos[s] + 5e-4 * mat[:, 2],
                  mat, rgba)  # fmt: skip
    for p in markers:
        _add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, (0.4 * d, 0, 0), p, rgba=TARGET_RGBA)


class FrameRenderer:
    """Offscreen RGB frames of one model with :func:`decorate`'s explanations, from a steady camera.

    The camera frames the bodies once, at construction (:func:`frame_camera`); ``track=True`` makes it
    follow the root body (a free base walking away). Close it, or use it as a context manager.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, width: int, height: int,
                 track: bool = False) -> None:  # fmt: skip
        if width < 1 or height < 1:
            raise ValueError(f"width, height: expected positive sizes, got {width}x{height}")
        vis = model.vis.global_
        vis.offwidth, vis.offheight = max(width, vis.offwidth), max(height, vis.offheight)
        self.model = model
        self.camera = mujoco.MjvCamera()
        frame_camera(model, data, self.camera)
        if track:
            self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            self.camera.trackbodyid = 1
        self._renderer = offscreen_renderer(model, width, height)

    def render(self, data: mujoco.MjData, markers=()) -> np.ndarray:
        """An ``(height, width, 3)`` uint8 frame of ``data`` (``markers``: task points, see :func:`decorate`)."""
        self._renderer.update_scene(data, camera=self.camera)
        decorate(self._renderer.scene, self.model, data, markers)
        return self._renderer.render().copy()

    @property
    def scene(self) -> mujoco.MjvScene:
        """The scene of the last frame (its geoms, decorations included)."""
        return self._renderer.scene

    def close(self) -> None:
        """Free the GL context."""
        self._renderer.close()

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


NO_DISPLAY = "render_mode='human' needs a display ({why}); use render_mode='rgb_array' for offscreen frames"


class HumanViewer:
    """``render_mode="human"``: MuJoCo's passive viewer (``mujoco.viewer.launch_passive``).

    :meth:`show` opens the window on its first call, syncs it on each call and opens a new one when the
    model changes (a new assembly at a reset or a reconfiguration); :meth:`close` closes it. A window
    the user closed stays closed until the model changes. The scene carries :func:`decorate`'s labels.
    Without a display (:func:`has_display`), construction raises a one-line :class:`UserError` (a
    ``RuntimeError``) naming ``render_mode='rgb_array'``; so does a failed launch. A pickled copy
    (a subprocess vector env) carries no window: it opens its own.
    """

    def __init__(self) -> None:
        if not has_display():
            raise UserError(NO_DISPLAY.format(why="DISPLAY and WAYLAND_DISPLAY are not set"))
        self._handle = None
        self._model: mujoco.MjModel | None = None

    def show(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Show ``data`` of ``model``: (re)open the window for a new model, then sync it."""
        if model is not self._model:
            self.close()
            self._handle = self._launch(model, data)
            self._model = model
            frame_camera(model, data, self._handle.cam)
        if not self._handle.is_running():
            return
        with self._handle.lock():
            self._handle.user_scn.ngeom = 0
            decorate(self._handle.user_scn, model, data)
        self._handle.sync()

    @staticmethod
    def _launch(model: mujoco.MjModel, data: mujoco.MjData):
        import mujoco.viewer

        try:
            return mujoco.viewer.launch_passive(model, data, show_left_ui=False, show_right_ui=False)
        except Exception as err:  # GLFW, a missing mjpython on macOS: one line, not a deep trace
            raise UserError(NO_DISPLAY.format(why=f"the viewer did not open: {err}")) from err

    def close(self) -> None:
        """Close the window (if one is open)."""
        if self._handle is not None:
            self._handle.close()
        self._handle, self._model = None, None

    def __getstate__(self) -> dict:
        return {"_handle": None, "_model": None}


def display_pose(asm: Assembly, params: ModuleParams | None = None) -> tuple[np.ndarray, str]:
    """A collision-free pose that shows the joints, and its description for a caption.

    The first of: every joint at ``+DISPLAY_ANGLE``, alternating ``±DISPLAY_ANGLE`` (in module order), the
    same at half the angle, ``q = 0`` (always collision-free: modules sit in their lattice cells).
    Locked joints stay at 0.
    """
    p = default_params() if params is None else params
    model = build_mjspec(asm, p).compile()
    data = mujoco.MjData(model)
    joints = joint_modules(model)
    a = DISPLAY_ANGLE
    signs = np.where(np.arange(asm.n_modules) % 2, -1.0, 1.0)
    locked = f" (locked: {', '.join(map(str, sorted(asm.locked)))}, at 0)" if asm.locked else ""
    for angle in (a, a / 2):
        for q, text in ((np.full(asm.n_modules, angle), f"every joint at {angle:g} rad"),
                        (angle * signs, f"joints at ±{angle:g} rad (even modules +, odd −)")):  # fmt: skip
            data.qpos[:] = q[joints]
            mujoco.mj_forward(model, data)
            if data.ncon == 0:
                return np.where(np.isin(np.arange(asm.n_modules), list(asm.locked)), 0.0, q), text + locked
    return np.zeros(asm.n_modules), "every joint at 0 rad"


def render_assembly(
    asm: Assembly,
    q: np.ndarray | None = None,
    width: int = 480,
    height: int = 360,
    params: ModuleParams | None = None,
) -> np.ndarray:
    """An ``(height, width, 3)`` uint8 picture of the assembly at module angles ``q`` (default zeros),
    drawn as every frame is (:func:`decorate`)."""
    if width < 1 or height < 1:
        raise ValueError(f"width, height: expected positive sizes, got {width}x{height}")
    model = build_mjspec(asm, default_params() if params is None else params).compile()
    data = mujoco.MjData(model)
    if q is not None:
        q = np.asarray(q, dtype=float)
        if q.shape != (asm.n_modules,):
            raise ValueError(f"q: expected shape ({asm.n_modules},), one angle per module, got {q.shape}")
        data.qpos[:] = q[joint_modules(model)]
    mujoco.mj_forward(model, data)
    with FrameRenderer(model, data, width, height) as renderer:
        return renderer.render(data)


LEGEND = (
    "blue: Ua blocks (passive connectors C2-C4: white marks)   orange: Ub blocks (active C1: red mark)\n"
    "grey Ub: a locked joint   gold wire box: the base module   mated faces are hidden between their plates\n"
    "floor: 10 cm squares (the lattice spacing 2d); a fixed base has no floor in its physics, so it is\n"
    "drawn just below the assembly's reach"
)


def scm_table(asm: Assembly, q: np.ndarray | None = None) -> list[list[str]]:
    """The cells of :meth:`Assembly.scm` as text: faces and ports as integers, the ``q`` row in radians."""
    S = asm.scm(q)
    n = asm.n_modules
    rows = [[str(round(v)) for v in S[i]] for i in range(n)]
    rows.append([f"{v:.2f}" for v in S[n, :n]] + [str(round(S[n, n]))])
    return rows


def explain_figure(asm: Assembly, q: np.ndarray, pose: str, width: int = 640, height: int = 480,
                   params: ModuleParams | None = None, title: str = ""):  # fmt: skip
    """A matplotlib figure that explains an assembly: its picture at module angles ``q`` left
    (:func:`render_assembly`); right its SCM as a table, its JSON, the pose (``pose``, e.g. from
    :func:`display_pose`) and a legend, under ``title``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = asm.n_modules
    fig = plt.figure(figsize=(2 * width / 100, height / 100), dpi=100)
    ax = fig.add_axes((0.0, 0.0, 0.5, 1.0))
    ax.imshow(render_assembly(asm, q, width, height, params))
    ax.set_axis_off()
    fig.text(0.52, 0.98, f"{title}\n" if title else "", fontsize=10, weight="bold", va="top")
    fig.text(0.52, 0.93, "spatial connection matrix S: S[i, j] = k when C1 of module i mates Ck of module j;\n"
             "column port: that mate's port; row q: the joint angles shown [rad]; S[q, port]: the base",
             fontsize=8, va="top")  # fmt: skip
    tab = fig.add_axes((0.54, 0.42, 0.44, 0.42))
    tab.set_axis_off()
    rows = [[label, *row] for label, row in zip([*map(str, range(n)), "q"], scm_table(asm, q), strict=True)]
    table = tab.table(cellText=rows, colLabels=["i \\ j", *map(str, range(n)), "port"], bbox=(0.0, 0.0, 1.0, 1.0),
                      cellLoc="center")  # fmt: skip
    table.auto_set_font_size(False)
    table.set_fontsize(min(9.0, 150 / (n + 2)))
    doc = json.dumps(asm.to_dict(), separators=(", ", ": "))
    fig.text(0.52, 0.38, "assembly JSON:\n" + textwrap.fill(doc, 80), fontsize=8, family="monospace", va="top")
    fig.text(0.52, 0.02, f"pose: {pose}\n{LEGEND}", fontsize=8, va="bottom")
    return fig


def save_figure(asm: Assembly, q: np.ndarray, pose: str, path: str | Path, width: int = 640, height: int = 480,
                params: ModuleParams | None = None, title: str = "") -> Path:  # fmt: skip
    """Write :func:`explain_figure` as a PNG (``path`` must end in ``.png``)."""
    import matplotlib.pyplot as plt

    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"path: expected a .png file, got {str(path)!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = explain_figure(asm, q, pose, width, height, params, title)
    try:
        fig.savefig(path)
    finally:
        plt.close(fig)
    return path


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
