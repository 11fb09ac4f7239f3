#!/usr/bin/env python3
"""How often a scripted grasp still lifts the PickAndPlace box under baselines' exploration noise.

A scripted policy goes above the box, down, closes the fingers for 4 steps and lifts 0.3 m. Each step its action
is replaced, as baselines' exploration does, with a uniform random one with probability 0.3, else has N(0, 0.2)
added (clipped to [-1, 1]), on the chosen action components only. Prints how often the box moved more than 1 cm
and rose more than 5 and 10 cm. `--untrained` puts a zero action in the scripted one's place: an untrained
actor's exploration. Compares envs that share the observation layout, e.g. the Bullet task and Gymnasium-Robotics'
own model:

  PYTHONPATH=build/python /usr/bin/python3 analysis/grasp_under_noise.py [--env FetchPickAndPlace] \\
      [--set grip_command=accumulated] [--noise-on all|xyz|a3|none] [--untrained] [--episodes 300]
  ... --env MujocoFetchPickAndPlace --set assets=<Gymnasium-Robotics>/gymnasium_robotics/envs/assets/fetch
"""

import argparse
import sys

import numpy as np

import env_args

NOISE_ON = {"all": [0, 1, 2, 3], "xyz": [0, 1, 2], "a3": [3], "none": []}


def scripted(o, t, z0, phase):
    """The scripted action from observation o (grip o[0:3], box o[3:6]); phase = [stage, step the close began]."""
    grip, box = o[:3], o[3:6]
    if phase[0] == 0:  # above the box, fingers open
        target, close = box + [0, 0, 0.05], 1.0
        if np.linalg.norm(target[:2] - grip[:2]) < 0.01:
            phase[0] = 1
    if phase[0] == 1:  # down around it
        target, close = box.copy(), 1.0
        if abs(grip[2] - box[2]) < 0.01:
            phase[:] = [2, t]
    if phase[0] == 2:  # close
        target, close = box.copy(), -1.0
        if t - phase[1] >= 4:
            phase[0] = 3
    if phase[0] == 3:  # lift
        target, close = np.array([grip[0], grip[1], z0 + 0.3]), -1.0
    return np.append(np.clip((target - grip) / 0.05, -1, 1), close)


def episode(env, seed, dims, untrained, rng):
    """How far the box got from its start, and its highest rise above it, in one episode."""
    obs, _ = env.reset(seed=seed)
    start = obs["observation"][3:6].copy()
    z0 = high = float(start[2])
    far = 0.0
    phase = [0, 0]
    t = 0
    while True:
        a = np.zeros(4) if untrained else scripted(obs["observation"], t, z0, phase)
        noisy = rng.uniform(-1, 1, 4) if rng.uniform() < 0.3 else np.clip(a + rng.normal(0, 0.2, 4), -1, 1)
        a[dims] = noisy[dims]
        obs, _, terminated, truncated, _ = env.step(a.astype(np.float32))
        high = max(high, float(obs["observation"][5]))
        far = max(far, float(np.linalg.norm(obs["observation"][3:6] - start)))
        if terminated or truncated:
            return far, high - z0
        t += 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    env_args.add(ap)
    ap.add_argument("--noise-on", default="all", choices=sorted(NOISE_ON), help="the noisy action components")
    ap.add_argument("--untrained", action="store_true", help="a zero action in place of the scripted one")
    ap.add_argument("--episodes", type=int, default=300)
    args = ap.parse_args()
    env = env_args.make("grasp_under_noise", args)
    if env.observation_space["observation"].shape != (25,):
        sys.exit(f"grasp_under_noise: {args.env} has no object in its observation (25 elements expected)")
    rng = np.random.default_rng(5)
    dims = NOISE_ON[args.noise_on]
    far, rise = np.array([episode(env, s, dims, args.untrained, rng) for s in range(args.episodes)]).T
    policy = "untrained" if args.untrained else "scripted"
    print(f"{args.env} {' '.join(args.set)} {policy}, noise on {args.noise_on}: {args.episodes} episodes, box moved "
          f"> 1 cm in {np.sum(far > 0.01)}, raised > 5 cm in {np.sum(rise > 0.05)}, > 10 cm in {np.sum(rise > 0.10)}")


if __name__ == "__main__":
    main()
