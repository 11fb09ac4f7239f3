#!/usr/bin/env python3
"""Where does a saved FetchSlide agent miss: near goals or far ones, short, long or wide?

Runs the agent's test episodes (mean action), splits their success by how far the goal lies from the puck's
start, and sorts each failed episode by where the puck ended against the line from its start to the goal:
never struck (moved less than 1 cm), short of the goal, past it, or wide of the line (the sideways error larger
than the error along it).

  PYTHONPATH=build/python /usr/bin/python3 analysis/slide_outcomes.py RUN_DIR/checkpoints/epoch_0030.agent \
      [--set KEY=VALUE for each of the run's env settings, e.g. puck_friction=0.2 floor=false] [--urdf FILE]

The agent's settings are those of configs/baselines/fetch_slide.yaml (3 x 256, no LayerNorm, a buffer of 19e6
transitions); a checkpoint only loads into the network shape and buffer size it was saved with.
"""

import argparse

import numpy as np

import aacher
import env_args

BINS = (0.0, 0.2, 0.4, 0.6, 1.0)  # goal distance from the puck's start, metres


def episode(env, agent, seed):
    """One test episode: the goal's distance from the puck's start, success at the last step, how far the puck
    moved, and where it ended along the line to the goal (> 0: short of it) and across it."""
    obs, _ = env.reset(seed=seed)
    start, goal = obs["achieved_goal"][:2].astype(float), obs["desired_goal"][:2].astype(float)
    u = (goal - start) / max(np.linalg.norm(goal - start), 1e-9)
    while True:
        obs, _, terminated, truncated, info = env.step(agent.act(obs, explore=False))
        if terminated or truncated:
            end = obs["achieved_goal"][:2].astype(float)
            e = goal - end
            along = float(e @ u)
            return (np.linalg.norm(goal - start), info["is_success"], np.linalg.norm(end - start), along,
                    float(np.linalg.norm(e - along * u)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    env_args.add_checkpoint(ap, episodes=200)
    env_args.add(ap, env_help="the env id (default FetchSlide)",
                 urdf_help="the run's env.urdf, where it is not the plugin's default arm")
    ap.set_defaults(env="FetchSlide")
    args = ap.parse_args()
    env = env_args.make("slide_outcomes", args)
    agent = env_args.load_agent("slide_outcomes", env, args)

    r = np.array([episode(env, agent, s) for s in aacher.eval_seeds(7, args.episodes)])
    dist, ok, moved, along, across = r.T
    print(f"test: {len(r)} episodes, success {ok.mean():.3f}")
    for lo, hi in zip(BINS, BINS[1:]):
        m = (dist >= lo) & (dist < hi)
        if m.any():
            print(f"  goal {lo:.1f}-{hi:.1f} m from the puck: {m.sum()} episodes, success {ok[m].mean():.3f}")
    f = ok == 0
    struck = moved >= 0.01
    wide = struck & (across > np.abs(along))
    short, past = f & struck & ~wide & (along > 0), f & struck & ~wide & (along <= 0)
    print(f"failed: {f.sum()} episodes; never struck {np.sum(f & ~struck)}, short {short.sum()}, "
          f"past the goal {past.sum()}, wide of the line {np.sum(f & wide)}")
    if (f & struck).any():
        print(f"  struck and failed: median error along the line {np.median(along[f & struck]):+.3f} m "
              f"(> 0: short), across it {np.median(across[f & struck]):.3f} m")


if __name__ == "__main__":
    main()
