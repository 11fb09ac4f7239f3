#!/usr/bin/env python3
"""Does a saved FetchPickAndPlace agent lift the box, or only push it?

Runs the agent's test episodes (mean action) and splits their success by where the goal is: on the table or in
the air, and the failed air-goal episodes by what went wrong: the box never raised, or raised and then still
held off the goal, let go by the agent's own a[3] >= 0 (which opens the fingers), or lost from the grip without
it. Then runs episodes with the agent's training exploration and counts how often the box rises above its
start, which bounds how many hindsight goals in the air the replay buffer gets.

  PYTHONPATH=build/python /usr/bin/python3 analysis/pick_and_place_lift.py RUN_DIR/checkpoints/epoch_0017.agent \
      [--urdf the run's env.urdf] [--env MujocoFetchPickAndPlace --set assets=DIR]
      [--trained-on MujocoFetchPickAndPlace: a checkpoint trained in the other simulator, played in --env's]

The agent's settings are those of configs/baselines/fetch_pick_and_place.yaml (3 x 256, no LayerNorm, a buffer of
19e6 transitions); a checkpoint only loads into the network shape and buffer size it was saved with.
"""

import argparse

import numpy as np

import aacher
import env_args


def episode(env, agent, seed, explore):
    """One episode: the goal's height above the box's start, success at the last step, the box's highest rise,
    whether the box ends in the grip (within 3 cm of the grip site), and whether a[3] >= 0 (opening the
    fingers) came after the highest rise."""
    obs, _ = env.reset(seed=seed)
    z0 = float(obs["achieved_goal"][2])
    goal_dz, rise, opened = float(obs["desired_goal"][2]) - z0, 0.0, False
    while True:
        a = agent.act(obs, explore=explore)
        obs, _, terminated, truncated, info = env.step(a)
        z = float(obs["achieved_goal"][2]) - z0
        if z > rise:
            rise, opened = z, False
        opened = opened or a[3] >= 0
        if terminated or truncated:
            held = np.linalg.norm(obs["observation"][6:9]) < 0.03  # object_rel_pos
            return goal_dz, info["is_success"], rise, held, opened


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    env_args.add_checkpoint(ap, episodes=200)
    env_args.add(ap, env_help="the env to play it on (default FetchPickAndPlace; or MujocoFetchPickAndPlace)",
                 urdf_help="the run's env.urdf, where it is not the plugin's default arm")
    args = ap.parse_args()
    env = env_args.make("pick_and_place_lift", args)

    agent = env_args.load_agent("pick_and_place_lift", env, args)

    test = np.array([episode(env, agent, s, False) for s in aacher.eval_seeds(7, args.episodes)])
    air = test[:, 0] > 0.01  # goals raised by at least 1 cm; the others lie on the table
    for name, m in (("on the table", ~air), ("in the air", air)):
        if not m.any():  # a rate over no episodes would print as nan
            print(f"test, goal {name}: 0 episodes")
            continue
        print(f"test, goal {name}: {m.sum()} episodes, success {test[m, 1].mean():.3f}, "
              f"box raised > 2 cm in {np.mean(test[m, 2] > 0.02):.3f}")
    failed = test[air & (test[:, 1] == 0)]
    lifted, held, opened = failed[:, 2] > 0.02, failed[:, 3] == 1, failed[:, 4] == 1
    print(f"test, goal in the air, failed: {len(failed)} episodes; box never raised > 2 cm in {np.sum(~lifted)}; "
          f"raised, then: still held off the goal in {np.sum(lifted & held)}, let go after a[3] >= 0 in "
          f"{np.sum(lifted & ~held & opened)}, lost without it in {np.sum(lifted & ~held & ~opened)}")

    rise = np.array([episode(env, agent, 1000 + s, True)[2] for s in range(args.episodes)])
    print(f"explore: {args.episodes} episodes, box raised > 2 cm in {np.mean(rise > 0.02):.3f}, "
          f"> 5 cm in {np.mean(rise > 0.05):.3f}, > 10 cm in {np.mean(rise > 0.10):.3f}")


if __name__ == "__main__":
    main()
