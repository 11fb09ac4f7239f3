#!/usr/bin/env python3
"""The statistics of the observations a saved Fetch agent meets, per component.

Plays the agent's episodes (mean action, or with its training exploration under --explore) and prints, for each
of the 25 observation components in Gymnasium-Robotics' Fetch layout, its mean, standard deviation and the 99th
percentile of |x|: what the agent's observation normaliser sees. Comparing two envs this way shows where their
observations differ, e.g. a run's checkpoint on the Bullet task without and with the floor, or Gymnasium-Robotics'
own model:

  PYTHONPATH=build/python /usr/bin/python3 analysis/obs_stats.py RUN/checkpoints/epoch_0019.agent --explore \\
      [--set floor=false] [--env MujocoFetchPickAndPlace --set assets=DIR]

The agent's settings are those of configs/baselines/fetch_pick_and_place.yaml (3 x 256, no LayerNorm, a buffer of
19e6 transitions); a checkpoint only loads into the network shape and buffer size it was saved with.
"""

import argparse
import sys

import numpy as np

import aacher
import env_args

NAMES = (["grip"] * 3 + ["object"] * 3 + ["object-grip"] * 3 + ["fingers"] * 2 + ["object rot"] * 3
         + ["object velp"] * 3 + ["object velr"] * 3 + ["grip velp"] * 3 + ["finger vel"] * 2)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    env_args.add_checkpoint(ap, episodes=60)
    ap.add_argument("--explore", action="store_true", help="act with the agent's training exploration")
    env_args.add(ap, env_help="the env to play it on (default FetchPickAndPlace; or MujocoFetchPickAndPlace)",
                 urdf_help="the run's env.urdf, where it is not the plugin's default arm")
    args = ap.parse_args()
    env = env_args.make("obs_stats", args)
    if env.observation_space["observation"].shape[0] != len(NAMES):
        sys.exit(f"obs_stats: {args.env} has no object in its observation")

    agent = env_args.load_agent("obs_stats", env, args)

    rows = []
    for seed in aacher.eval_seeds(11, args.episodes):
        obs, _ = env.reset(seed=seed)
        while True:
            obs, _, terminated, truncated, _ = env.step(agent.act(obs, explore=args.explore))
            rows.append(obs["observation"].copy())
            if terminated or truncated:
                break
    x = np.array(rows)
    print(f"{args.env}, {args.episodes} episodes ({'exploring' if args.explore else 'mean action'}), {len(x)} steps")
    print(f"{'':>2} {'component':<12} {'mean':>9} {'std':>9} {'p99 |x|':>9}")
    for i, name in enumerate(NAMES):
        print(f"{i:>2} {name:<12} {x[:, i].mean():9.4f} {x[:, i].std():9.4f} {np.percentile(np.abs(x[:, i]), 99):9.4f}")


if __name__ == "__main__":
    main()
