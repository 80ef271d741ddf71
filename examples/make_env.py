"""Make Track-v0 and Locomotion-v0 and run the analytic base policy: the zero residual action.

    python examples/make_env.py --steps 300 --seed 0

Each reset samples a new assembly; with the action 0 the base controller acts alone: the tuned adaptive
controller on Track-v0's reference, and on Locomotion-v0's gait, a central pattern generator
(docs/envs.md, docs/locomotion.md).
"""

import argparse

import gymnasium as gym
import numpy as np

import m2r_gym

gym.register_envs(m2r_gym)  # importing m2r_gym registers the envs; this line says so to linters

# what each env reports in info at every step, beside the weighted reward terms (reward_*)
REPORTED = {"m2r_gym/Track-v0": ("rms_error", "power"), "m2r_gym/Locomotion-v0": ("forward_speed", "distance", "power")}


def run(env_id: str, steps: int, seed: int) -> None:
    env = gym.make(env_id)
    obs, info = env.reset(seed=seed)
    sim = env.unwrapped.sim  # the loaded assembly: its MuJoCo model, generated dynamics, controller
    print(f"{env_id}: {sim.assembly} ({info['n_dof']} joints), action {env.action_space.shape}")
    print("  observation:", {key: value.shape for key, value in obs.items()})  # padded slots: docs/envs.md
    action = np.zeros(env.action_space.shape, np.float32)  # zero residual: the analytic baseline
    infos, total = [], 0.0
    for _ in range(steps):
        _, reward, terminated, truncated, info = env.step(action)
        infos.append(info)
        total += reward
        if terminated or truncated:  # truncated after episode_seconds (500 steps); terminated if unstable
            break
    terms = ", ".join(f"{k} {v:.3g}" for k, v in info.items() if k.startswith("reward_"))
    print(f"  {len(infos)} steps ({info['time']:.2f} s), return {total:.3f}, last step's reward terms: {terms}")
    for key in REPORTED[env_id]:
        print(f"  mean {key}: {np.mean([i[key] for i in infos]):.4g}")
    env.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=300, help="agent steps per env (50 Hz)")
    ap.add_argument("--seed", type=int, default=0, help="reset seed: which assembly and episode")
    args = ap.parse_args()
    for env_id in REPORTED:
        run(env_id, args.steps, args.seed)


if __name__ == "__main__":
    main()
