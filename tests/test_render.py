"""Pictures that explain an assembly (m2r_gym.sim.render): labels, base, connectors, floor, pose, SCM beside it."""

import json

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from m2r_gym import Assembly, sample_assembly
from m2r_gym.cli import main
from m2r_gym.sim.model import build_model, joint_modules
from m2r_gym.sim.render import (
    ACTIVE_RGBA,
    BASE_RGBA,
    DISPLAY_ANGLE,
    PASSIVE_RGBA,
    TARGET_RGBA,
    FrameRenderer,
    display_pose,
    explain_figure,
    reach,
    render_assembly,
    save_figure,
)

DECOR = mujoco.mjtCatBit.mjCAT_DECOR


def _frame(asm: Assembly, base: str = "fixed", markers=()) -> list[mujoco.MjvGeom]:
    """The decorations of one rendered frame of ``asm`` at ``q = 0``."""
    model = build_model(asm, base=base)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with FrameRenderer(model, data, 64, 48) as fr:
        fr.render(data, markers)
        return [g for g in fr.scene.geoms[: fr.scene.ngeom] if g.category == DECOR]


def test_one_label_per_module_and_the_base_named():
    asm = Assembly.paper_config("double_branch").relabel([3, 0, 1, 2, 5, 4])  # base 0 becomes module 3
    labels = [g.label for g in _frame(asm) if g.type == mujoco.mjtGeom.mjGEOM_LABEL]
    assert len(labels) == asm.n_modules
    assert sorted(labels) == sorted([*(str(m) for m in range(6) if m != 3), "3 base"])


def test_label_sits_on_its_module():
    asm = Assembly.paper_config("c")
    model = build_model(asm)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with FrameRenderer(model, data, 64, 48) as fr:
        fr.render(data)
        labels = {g.label: np.array(g.pos) for g in fr.scene.geoms[: fr.scene.ngeom] if g.label}
    for m in range(asm.n_modules):
        text = f"{m} base" if m == asm.base else str(m)
        np.testing.assert_allclose(labels[text], data.body(f"m{m}_a").xpos, atol=1e-6)


def test_connector_marks_base_box_and_markers():
    asm = Assembly.paper_config("c")
    geoms = _frame(asm, markers=[np.zeros(3)])
    discs = [g.rgba for g in geoms if g.type == mujoco.mjtGeom.mjGEOM_CYLINDER]
    assert len(discs) == 4 * asm.n_modules
    assert sum(np.allclose(c, ACTIVE_RGBA) for c in discs) == asm.n_modules  # one C1 per module
    assert sum(np.allclose(c, PASSIVE_RGBA) for c in discs) == 3 * asm.n_modules  # C2, C3, C4
    boxes = [g for g in geoms if g.type == mujoco.mjtGeom.mjGEOM_LINEBOX]
    assert len(boxes) == 1 and np.allclose(boxes[0].rgba, BASE_RGBA) and np.allclose(boxes[0].pos, 0)
    spheres = [g for g in geoms if g.type == mujoco.mjtGeom.mjGEOM_SPHERE]
    assert len(spheres) == 1 and np.allclose(spheres[0].rgba, TARGET_RGBA, atol=1e-6)


def test_fixed_base_gets_a_drawn_floor_below_its_reach_a_free_base_keeps_its_own():
    asm = Assembly.paper_config("double_branch")
    planes = [g for g in _frame(asm) if g.type == mujoco.mjtGeom.mjGEOM_PLANE]
    assert len(planes) == 1 and planes[0].pos[2] < -reach(build_model(asm))
    assert not [g for g in _frame(asm, base="free") if g.type == mujoco.mjtGeom.mjGEOM_PLANE]


def test_reach_bounds_every_geom_in_any_pose():
    rng = np.random.default_rng(0)
    for _ in range(5):
        asm = sample_assembly(rng, n_modules=(2, 8))
        model = build_model(asm)
        data = mujoco.MjData(model)
        r = reach(model)
        for _ in range(20):
            data.qpos[:] = rng.uniform(-np.pi / 2, np.pi / 2, model.nq)
            mujoco.mj_kinematics(model, data)
            far = np.linalg.norm(data.geom_xpos, axis=1) + model.geom_rbound
            assert far.max() <= r + 1e-9
        assert r < 2 * model.stat.extent + 0.2  # and it is not a uselessly loose bound


def test_display_pose_shows_the_joints_without_collisions():
    rng = np.random.default_rng(1)
    bent = 0
    for _ in range(20):
        asm = sample_assembly(rng, n_modules=(2, 8))
        q, text = display_pose(asm)
        model = build_model(asm)
        data = mujoco.MjData(model)
        data.qpos[:] = q[joint_modules(model)]
        mujoco.mj_forward(model, data)
        assert data.ncon == 0, text
        assert np.all(q[list(asm.locked)] == 0)
        bent += bool(np.abs(q).max() > 0)
        if text.startswith("every joint at 0.5"):
            assert np.allclose(q[list(asm.actuated)], DISPLAY_ANGLE)
    assert bent >= 18


def test_two_assemblies_and_two_poses_give_different_pictures():
    a, c = Assembly.paper_config("a"), Assembly.paper_config("c")
    img_a, img_c = render_assembly(a, width=96, height=72), render_assembly(c, width=96, height=72)
    assert np.abs(img_a.astype(int) - img_c).mean() > 2
    bent = render_assembly(c, q=display_pose(c)[0], width=96, height=72)
    assert np.abs(bent.astype(int) - img_c).mean() > 2


def _figure_texts(fig) -> tuple[list[list[str]], list[str]]:
    """The SCM table's cells (row label first) and the free texts of an explain figure."""
    (table,) = [t for ax in fig.axes for t in ax.tables]
    cells = table.get_celld()
    n_rows, n_cols = max(r for r, _ in cells) + 1, max(c for _, c in cells) + 1
    grid = [[cells[r, c].get_text().get_text() for c in range(n_cols)] for r in range(n_rows)]
    return grid, [t.get_text() for t in fig.texts]


def test_the_figure_prints_the_scm_and_the_json_of_the_assembly():
    asm = Assembly.paper_config("c")
    q, pose = display_pose(asm)
    fig = explain_figure(asm, q, pose, width=96, height=72, title="c")
    grid, texts = _figure_texts(fig)
    n = asm.n_modules
    assert grid[0] == ["i \\ j", *map(str, range(n)), "port"]
    assert [row[0] for row in grid[1:]] == [*map(str, range(n)), "q"]
    np.testing.assert_allclose(np.array([row[1:] for row in grid[1:]], float), asm.scm(q), atol=5e-3)
    (doc,) = [t for t in texts if t.startswith("assembly JSON:")]
    assert Assembly.from_dict(json.loads(doc.split("\n", 1)[1].replace("\n", " "))) == asm
    assert any(pose in t for t in texts)


def test_show_writes_the_explained_figure(tmp_path, capsys):
    src = tmp_path / "c.json"
    Assembly.paper_config("c").save(src)
    out = tmp_path / "c.png"
    assert main(["show", str(src), "--out", str(out), "--width", "200", "--height", "150"]) == 0
    assert iio.imread(out).shape[:2] == (150, 400)  # the picture and, beside it, the SCM and the JSON
    with pytest.raises(SystemExit) as exit_:  # refused by the argument parser, before any work
        main(["show", str(src), "--out", str(tmp_path / "c.jpg")])
    assert exit_.value.code == 2 and "expected a .png file" in capsys.readouterr().err


def test_demo_writes_an_explained_figure_per_assembly(tmp_path):
    assert main(["demo", "--out", str(tmp_path), "--count", "2"]) == 0
    for i in range(2):
        assert iio.imread(tmp_path / f"assembly_{i}.png").shape[:2] == (480, 1280)
        Assembly.load(tmp_path / f"assembly_{i}.json")


def test_save_figure_refuses_other_formats(tmp_path):
    asm = Assembly.paper_config("a")
    with pytest.raises(ValueError, match="expected a .png file"):
        save_figure(asm, np.zeros(3), "q = 0", tmp_path / "a.svg")


def test_the_docs_picture_matches_its_json():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    doc = (root / "docs" / "assemblies.md").read_text()
    shown = doc.split("## Reading a picture of an assembly", 1)[1].split("```json\n", 1)[1].split("```", 1)[0]
    asm = Assembly.load(root / "docs" / "figures" / "show_example.json")
    assert Assembly.from_json(shown) == asm
    png = root / "docs" / "figures" / "show_example.png"
    assert png.stat().st_size < 300_000 and iio.imread(png).shape[:2] == (480, 1280)
