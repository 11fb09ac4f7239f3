#!/usr/bin/env python3
"""Where does a saved FetchSlide agent miss: near goals or far ones, short, long or wide?

Runs the agent's test episodes (mean action), splits their success by how far the goal lies from the puck's
start, and sorts each failed episode by where the puck ended against the line from its start to the goal:
never struck (moved less than 1 cm), short of the goal, past it, or wide of the line (the sideways error larger
than the error along it).

  PYTHONPATH=build/python /usr/bin/python3 scripts/slide_outcomes.py RUN_DIR/checkpoints/epoch_0030.agent \
      [--puck-friction the run's env.puck_friction] [--urdf the run's env.urdf]

The agent's settings are those of configs/baselines/fetch_slide.yaml (3 x 256, no LayerNorm, a buffer of 19e6
transitions); a checkpoint only loads into the network shape and buffer size it was saved with.
"""

import argparse
import sys

import numpy as np

import aacher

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
    ap.add_argument("checkpoint")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--buffer-size", type=int, default=19000000, help="the run's agent.buffer_size")
    ap.add_argument("--puck-friction", type=float, help="the run's env.puck_friction, where it is not the default")
    ap.add_argument("--urdf", help="the run's env.urdf, where it is not the plugin's default arm")
    args = ap.parse_args()
    if args.episodes < 1:
        sys.exit(f"slide_outcomes: --episodes must be at least 1, got {args.episodes}")

    settings = {}
    if args.urdf:
        settings["urdf"] = args.urdf
    if args.puck_friction is not None:
        settings["puck_friction"] = args.puck_friction
    try:  # a bad setting raises aacher.ConfigError (a ValueError), a plugin's or a load's failure RuntimeError
        env = aacher.make("FetchSlide", **settings)
        agent = aacher.make_agent("ddpg_her", env, layernorm=False, buffer_size=args.buffer_size)
        agent.load(args.checkpoint)
    except (ValueError, RuntimeError) as e:
        sys.exit(f"slide_outcomes: {e}")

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
