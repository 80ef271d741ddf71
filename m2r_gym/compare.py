"""The main job: the analytic controllers and the learned agents on the same held-out assemblies.

    m2r compare --out out/compare          # or: python baselines/evaluate.py --out out/compare

Every method sees the same test-split assemblies × episodes × seeds of Track-v0, with the same randomised
friction, disturbance and payload (they depend only on the seed): PD, computed torque, the adaptive
controller (model-free and model-based), pure RL and residual RL over the adaptive controller.
Writes ``results.csv``, ``results.md``, a bar chart and an example trajectory plot.

Loading an agent unpickles code: only load agent files you trust. By default the agents shipped in
``m2r_gym/agents/`` are loaded, and nothing else.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from m2r_gym.assembly import Assembly
from m2r_gym.sampling import sample_assembly
from m2r_gym.split import split_of

AGENTS = Path(__file__).resolve().parent / "agents"
DEFAULT_AGENTS = {"residual_rl": AGENTS / "track_residual_ppo", "pure_rl": AGENTS / "track_pure_ppo"}
ANALYTIC = ("pd", "computed_torque", "adaptive_model_free", "adaptive")
METHODS = (*ANALYTIC, "pure_rl", "residual_rl")
COLUMNS = ("method", "env", "n_episodes", "rms_error_mean", "rms_error_ci95", "max_error_mean", "rms_torque_mean",
           "success_rate")  # fmt: skip
SUCCESS_RMS = 0.005  # [rad]: an episode succeeds when it stays stable with an RMS tracking error below this


class Agent:
    """A trained SB3 agent with its observation normalisation and frame stack, acting on single observations.

    ``Agent.load(path)`` reads a run saved by ``baselines/train.py``; the constructor wraps a model in
    memory (``baselines/train.py`` validates its checkpoints this way, with the live normalisation).
    """

    def __init__(self, model, run: dict, norm=None) -> None:
        self.model, self.run, self.norm = model, run, norm
        self.stack = None
        n_stack = run["config"].get("frame_stack")
        if n_stack:  # the model saw the last n_stack (normalised) observations, as VecFrameStack gave them
            from stable_baselines3.common.vec_env.stacked_observations import StackedObservations

            space = norm.observation_space if norm is not None else _spaces_env(run).observation_space
            self.stack = StackedObservations(1, int(n_stack), space)
        self.reset()

    @classmethod
    def load(cls, path: str | Path) -> Agent:
        """The agent saved in run folder ``path`` (``model.zip``, ``run.json``, ``vecnormalize.pkl``)."""
        try:
            from sb3_contrib import RecurrentPPO
            from stable_baselines3 import PPO, SAC, TD3
            from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
        except ImportError:
            raise ValueError(
                "agent: loading agents needs stable-baselines3 and sb3-contrib: pip install 'm2r_gym[train]'"
            ) from None

        path = Path(path)
        if not (path / "model.zip").exists() or not (path / "run.json").exists():
            raise ValueError(f"agent: {path} has no model.zip and run.json (train one with baselines/train.py)")
        run = json.loads((path / "run.json").read_text())
        algos = {"ppo": PPO, "recurrentppo": RecurrentPPO, "sac": SAC, "td3": TD3}
        model = algos[run["algo"]].load(path / "model.zip", device="cpu")
        norm = None
        if (path / "vecnormalize.pkl").exists():
            env = _spaces_env(run)
            norm = VecNormalize.load(str(path / "vecnormalize.pkl"), DummyVecEnv([lambda: env]))
            norm.training = False
        return cls(model, run, norm)

    def reset(self) -> None:
        """Call at the start of every episode (clears the frame stack and a recurrent policy's state)."""
        self._first, self._state = True, None

    @property
    def residual(self) -> bool:
        return self.run["mode"] == "residual"

    def predict(self, obs):
        if self.norm is not None:
            obs = self.norm.normalize_obs(obs)
        if self.stack is not None:
            batch = {k: v[None] for k, v in obs.items()}
            if self._first:
                obs = self.stack.reset(batch)
            else:
                obs, _ = self.stack.update(batch, np.zeros(1, bool), [{}])
            obs = {k: v[0] for k, v in obs.items()}
        action, self._state = self.model.predict(obs, state=self._state, episode_start=np.array([self._first]),
                                                 deterministic=True)  # fmt: skip
        self._first = False
        return action


def _spaces_env(run: dict):
    """A Track-v0 env with the observation space of the agent of ``run`` (single frame)."""
    from m2r_gym.envs import TrackEnv

    return TrackEnv(n_modules=tuple(run["env_kwargs"].get("n_modules", (2, 6))))


def split_assemblies(count: int, seed: int, n_modules: tuple[int, int] = (2, 6), split: str = "test") -> list[Assembly]:
    """``count`` distinct assemblies of ``split`` (``"test"``: never seen in training), fixed by ``seed``."""
    rng = np.random.default_rng(seed)
    out: dict[str, Assembly] = {}
    while len(out) < count:
        asm = sample_assembly(rng, n_modules=n_modules, locked_terminal=True)
        if asm.actuated and split_of(asm) == split:
            out.setdefault(asm.canonical_hash(), asm)
    return list(out.values())


@dataclass
class Episode:
    """One episode's metrics and its error trace."""

    rms_error: float
    max_error: float
    rms_torque: float
    unstable: bool
    errors: np.ndarray  # (steps, n_dof): q_d − q at the agent steps


def run_episode(
    method: str, asm: Assembly, seed: int, agent: Agent | None, episode_seconds: float, n_modules: tuple[int, int]
) -> Episode:
    """One Track-v0 episode on ``asm``, with spaces padded as for assemblies of ``n_modules`` (the agents')."""
    from m2r_gym.envs import TrackEnv

    base = method if method in ANALYTIC else ("adaptive" if agent is not None and agent.residual else None)
    hi = n_modules[1]
    # the agent's action space: its run may have trained with the friction feed-forward half
    feedforward = agent is not None and bool(agent.run["env_kwargs"].get("friction_feedforward", False))
    env = TrackEnv(assembly=asm, base_controller=base, split=None, episode_seconds=episode_seconds,
                   max_dof=hi - 1, max_modules=hi, friction_feedforward=feedforward)  # fmt: skip
    obs, _ = env.reset(seed=seed)
    if agent is not None:
        agent.reset()
    n = env.n_dof
    zero = np.zeros(env.action_space.shape, np.float32)
    mse, mse_tau, errors, unstable = [], [], [], False
    while True:
        action = zero if agent is None else agent.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        unstable |= info["unstable"]
        mse.append(info["mse_error"])
        mse_tau.append(info["mse_torque"])
        errors.append(obs["joints"][:n, 4].copy())
        if terminated or truncated:
            break
    err = np.array(errors)
    rms_torque = float(np.sqrt(np.mean(mse_tau)) * env.tau_max)
    return Episode(float(np.sqrt(np.mean(mse))), float(np.abs(err).max()), rms_torque, bool(unstable), err)


def compare(
    out: str | Path,
    agents: dict[str, str | Path] | None = None,
    n_assemblies: int = 10,
    episodes: int = 2,
    n_modules: tuple[int, int] = (2, 6),
    seed: int = 2024,
    episode_seconds: float = 10.0,
    methods: tuple[str, ...] = METHODS,
    progress: bool = True,
) -> list[dict]:
    """Evaluate ``methods`` on the same episodes; write the results into ``out``; return the rows."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    agents = DEFAULT_AGENTS if agents is None else agents
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise ValueError(f"methods: unknown {unknown}; expected some of {METHODS}")
    loaded = {m: Agent.load(agents[m]) for m in methods if m not in ANALYTIC}
    for m, agent in loaded.items():
        trained = tuple(agent.run["env_kwargs"].get("n_modules", (2, 6)))
        if trained != tuple(n_modules):
            raise ValueError(f"n_modules: the {m} agent was trained on {trained}, not {tuple(n_modules)}")
    assemblies = split_assemblies(n_assemblies, seed, tuple(n_modules))
    jobs = [(a, e) for a in range(len(assemblies)) for e in range(episodes)]
    results: dict[str, list[Episode]] = {}
    bar = tqdm(total=len(methods) * len(jobs), desc="compare", disable=not progress)
    for method in methods:
        results[method] = []
        for a, e in jobs:
            results[method].append(run_episode(method, assemblies[a], seed + 1000 * a + e, loaded.get(method),
                                               episode_seconds, tuple(n_modules)))  # fmt: skip
            bar.update()
    bar.close()
    rows, medians = [], {}
    for method, eps in results.items():
        medians[method] = float(np.median([ep.rms_error for ep in eps]))
        rms = np.array([ep.rms_error for ep in eps])
        ok = [not ep.unstable and ep.rms_error < SUCCESS_RMS for ep in eps]
        rows.append({"method": method, "env": "m2r_gym/Track-v0", "n_episodes": len(eps),
                     "rms_error_mean": float(rms.mean()),
                     "rms_error_ci95": float(1.96 * rms.std(ddof=1) / np.sqrt(len(rms))) if len(rms) > 1 else 0.0,
                     "max_error_mean": float(np.mean([ep.max_error for ep in eps])),
                     "rms_torque_mean": float(np.mean([ep.rms_torque for ep in eps])),
                     "success_rate": float(np.mean(ok))})  # fmt: skip
    with open(out / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    meta = {"assemblies": [a.to_dict() for a in assemblies], "episodes": episodes, "seed": seed,
            "episode_seconds": episode_seconds, "agents": {m: str(agents[m]) for m in loaded}}  # fmt: skip
    (out / "episodes.json").write_text(json.dumps(meta, indent=1))
    (out / "results.md").write_text(markdown_table(rows, medians))
    plot_bars(rows, out / "rms_error.png")
    plot_example(results, out / "example_trajectory.png")
    return rows


def markdown_table(rows: list[dict], medians: dict[str, float]) -> str:
    lines = ["| method | episodes | RMS error [rad], mean ± 95 % CI | median | max error [rad] | RMS torque [N·m] "
             "| success |", "|---|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
    for r in rows:
        lines.append(f"| {r['method']} | {r['n_episodes']} | {r['rms_error_mean']:.5f} ± {r['rms_error_ci95']:.5f} | "
                     f"{medians[r['method']]:.5f} | {r['max_error_mean']:.4f} | {r['rms_torque_mean']:.3f} | "
                     f"{r['success_rate']:.2f} |")  # fmt: skip
    by = {r["method"]: r for r in rows}
    if "residual_rl" in by and "adaptive" in by:
        gain = 1 - by["residual_rl"]["rms_error_mean"] / by["adaptive"]["rms_error_mean"]
        gain_median = 1 - medians["residual_rl"] / medians["adaptive"]
        lines += [
            "",
            f"Residual RL vs the adaptive controller alone: {100 * gain:+.1f} % lower mean RMS error, "
            f"{100 * gain_median:+.1f} % lower median (target: at least 20 % on the mean; goal 30 %).",
        ]
    if "residual_rl" in by and "pure_rl" in by:
        lines.append(f"Residual RL vs pure RL: {by['residual_rl']['rms_error_mean']:.5f} vs "
                     f"{by['pure_rl']['rms_error_mean']:.5f} rad.")  # fmt: skip
    return "\n".join(lines) + "\n"


def plot_bars(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.8))
    names = [r["method"] for r in rows]
    ax.bar(names, [r["rms_error_mean"] for r in rows], yerr=[r["rms_error_ci95"] for r in rows], capsize=4,
           color=["#999999"] * 4 + ["#d62728", "#2ca02c"][: len(rows) - 4])  # fmt: skip
    ax.set_yscale("log")
    ax.set_ylabel("RMS tracking error [rad]")
    ax.set_title("Track-v0, held-out assemblies (mean ± 95 % CI)")
    ax.tick_params(axis="x", rotation=20)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_example(results: dict[str, list[Episode]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    for method, style in (("adaptive", "-"), ("residual_rl", "--"), ("pd", ":")):
        if method in results:
            err = results[method][0].errors
            ax.plot(np.arange(len(err)) * 0.02, np.abs(err).max(axis=1), style, label=method)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("max joint error [rad]")
    ax.set_yscale("log")
    ax.set_title("First held-out episode")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
