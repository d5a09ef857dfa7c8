"""Train PPO on a geta balance env with stable-baselines3 and compare it with the LQR baseline.

Needs the ``[train]`` extra (stable-baselines3, torch, tensorboard, tqdm, rich):

    pip install -e ".[train]"
    python training/ppo_balance.py --feet geta --steps 2000000 --n-envs 16 --num-threads 2

The training batch is :func:`geta.sb3.make_vec_env`: one Rust batch stepped on ``--num-threads``
threads, with SB3's VecEnv semantics. Both policies are then evaluated with :func:`geta.evaluate` on
the same seeded episodes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym

import geta
from geta.baselines import LQRBalance


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="geta/SagittalCylinder-v0")
    parser.add_argument("--feet", default="flat", choices=["flat", "geta"])
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--n-envs", type=int, default=16)
    parser.add_argument("--num-threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/ppo_balance"))
    parser.add_argument("--eval-episodes", type=int, default=20)
    args = parser.parse_args()

    from stable_baselines3 import PPO

    from geta.sb3 import make_vec_env

    kwargs = {"feet": args.feet} if "Sagittal" in args.env else {}
    venv = make_vec_env(args.env, args.n_envs, args.num_threads, seed=args.seed, **kwargs)
    model = PPO("MlpPolicy", venv, seed=args.seed, verbose=1, tensorboard_log=str(args.out))
    model.learn(total_timesteps=args.steps, progress_bar=True)
    model.save(args.out / "model")

    env = gym.make(args.env, **kwargs)
    for name, policy in (("PPO", model), ("LQR baseline", LQRBalance(env))):
        result = geta.evaluate(policy, env, n_episodes=args.eval_episodes, seed=10_000)
        print(f"{name}: success {result.success_rate:.0%}, mean return {result.returns.mean():.1f}")


if __name__ == "__main__":
    main()
