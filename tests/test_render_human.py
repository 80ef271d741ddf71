"""``render_mode="human"``: :class:`m2r_gym.sim.render.HumanViewer` over MuJoCo's passive viewer.

No display exists here, so the viewer itself is replaced by a recording stand-in; the no-display and
failed-launch errors are the real code paths.
"""

import contextlib
import copy
import pickle
import sys

import gymnasium as gym
import mujoco
import mujoco.viewer
import numpy as np
import pytest

import m2r_gym
from m2r_gym import Assembly
from m2r_gym.envs import TrackEnv
from m2r_gym.sim.model import build_model
from m2r_gym.sim.render import HumanViewer


class FakeHandle:
    """What ``launch_passive`` returns, recording the calls: a camera, a user scene, lock, sync, close."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data
        self.cam = mujoco.MjvCamera()
        self.user_scn = mujoco.MjvScene(model, maxgeom=10000)
        self.syncs, self.closed, self.running = 0, False, True

    def is_running(self) -> bool:
        return self.running and not self.closed

    def lock(self):
        return contextlib.nullcontext()

    def sync(self) -> None:
        self.syncs += 1

    def close(self) -> None:
        self.closed = True


@pytest.fixture
def launches(monkeypatch):
    """Every handle the viewer launches, with a display pretended."""
    handles: list[FakeHandle] = []

    def launch(model, data, **kwargs):
        handles.append(FakeHandle(model, data))
        return handles[-1]

    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch)
    return handles


def _model_data(name: str = "a") -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = build_model(Assembly.paper_config(name))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_without_a_display_the_error_is_one_line_naming_rgb_array(monkeypatch):
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="render_mode='rgb_array'") as err:
        HumanViewer()
    assert "DISPLAY" in str(err.value) and "\n" not in str(err.value)
    monkeypatch.setenv("WAYLAND_DISPLAY", "wayland-0")  # a Wayland session is a display too
    HumanViewer()


def test_a_failed_launch_is_one_line_naming_rgb_array(monkeypatch):
    def launch(model, data, **kwargs):
        raise mujoco.FatalError("gladLoadGL error")

    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch)
    with pytest.raises(RuntimeError, match=r"viewer did not open: gladLoadGL error\); use render_mode='rgb_array'"):
        HumanViewer().show(*_model_data())


def test_one_window_per_model_synced_at_every_show_and_closed(launches):
    viewer = HumanViewer()
    model, data = _model_data("a")
    viewer.show(model, data)
    viewer.show(model, data)
    assert len(launches) == 1 and launches[0].syncs == 2 and launches[0].model is model
    assert launches[0].cam.distance > 0  # framed on the assembly, not MuJoCo's default view
    labels = [g.label for g in launches[0].user_scn.geoms[: launches[0].user_scn.ngeom] if g.label]
    assert labels == ["0 base", "1", "2"]  # the scene is rebuilt at each sync, not appended to
    new_model, new_data = _model_data("c")  # a new assembly (reset or reconfiguration)
    viewer.show(new_model, new_data)
    assert launches[0].closed and len(launches) == 2 and launches[1].model is new_model
    viewer.close()
    assert launches[1].closed
    viewer.close()  # closing twice is harmless


def test_a_window_the_user_closed_stays_closed_until_the_model_changes(launches):
    viewer = HumanViewer()
    model, data = _model_data()
    viewer.show(model, data)
    launches[0].running = False
    viewer.show(model, data)
    assert len(launches) == 1 and launches[0].syncs == 1
    viewer.show(*_model_data("c"))
    assert len(launches) == 2 and launches[1].syncs == 1


def test_a_pickled_viewer_carries_no_window(launches):
    viewer = HumanViewer()
    viewer.show(*_model_data())
    copy = pickle.loads(pickle.dumps(viewer))
    copy.show(*_model_data())
    assert len(launches) == 2 and not launches[0].closed  # the copy opened its own; the original's stays


def test_an_env_without_a_display_fails_at_make_with_one_line(monkeypatch):
    gym.register_envs(m2r_gym)
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="use render_mode='rgb_array'"):
        gym.make("m2r_gym/Track-v0", render_mode="human")


def test_an_env_in_human_mode_syncs_at_reset_step_and_render_a_window_per_assembly(launches):
    env = TrackEnv(n_modules=3, render_mode="human", reconfigure_prob=1.0)
    env.reset(seed=0)
    assert len(launches) == 1 and launches[0].syncs == 1 and launches[0].model is env.sim.model
    model = env.sim.model
    for _ in range(3):
        env.step(np.zeros(env.action_space.shape))
    assert env.render() is None
    assert env.sim.model is not model and launches[-1].model is env.sim.model  # reconfigured: a new window
    assert sum(h.syncs for h in launches) == 1 + 3 + 1 and all(h.closed for h in launches[:-1])
    copy.deepcopy(env)  # pickles without the window
    env.reset(seed=1)
    assert launches[-1].model is env.sim.model and launches[-2].closed
    env.close()
    assert launches[-1].closed
