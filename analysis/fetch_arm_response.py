#!/usr/bin/env python3
"""How the Fetch gripper follows actions: how far a step moves it, and whether it stops when the action does.

First the move of one step along x, y and z at |a| = 1 and 0.2, as a fraction of 0.05 m x a (the second of two
steps from the start pose, once under way), and one finger's opening step by step under a few a[3] sequences. Then
from 6 starts in the workspace, 3 steps at full speed along each of the 26 axis and diagonal directions that stay
inside it, then 3 steps of zero action: counts the moves after which the gripper goes on moving more than 1 cm, and
prints the sideways (y) move from the start pose step by step. Runs on any env with Fetch's action and observation,
e.g. Gymnasium-Robotics' own model:

  PYTHONPATH=build/python /usr/bin/python3 analysis/fetch_arm_response.py [--urdf robots/fetch/fetch.urdf] \
      [--env MujocoFetchPickAndPlace --set assets=<Gymnasium-Robotics>/gymnasium_robotics/envs/assets/fetch]
"""

import argparse
import itertools

import numpy as np

import env_args

STARTS = [[1.34, 0.75, 0.535], [1.2, 0.6, 0.43], [1.48, 0.9, 0.43], [1.2, 0.9, 0.7], [1.48, 0.6, 0.8],
          [1.34, 0.75, 0.43]]


def move(env, start, direction):
    """Grip positions: after settling at `start`, then after each of 3 full-speed and 3 zero steps."""
    obs, _ = env.reset(seed=3)
    for _ in range(20):  # a slow approach, so the move starts from rest
        d = np.clip(0.3 * (np.array(start) - obs["observation"][0:3]) / 0.05, -1, 1)
        obs, *_ = env.step(np.append(d, 0).astype(np.float32))
    path = [obs["observation"][0:3].copy()]
    for t in range(6):
        a = np.array(list(direction) + [0] if t < 3 else [0, 0, 0, 0], np.float32)
        obs, *_ = env.step(a)
        path.append(obs["observation"][0:3].copy())
    return np.array(path)


def step_fraction(env, axis, a):
    """The second step's move along `axis` at action a, over 0.05 a."""
    env.reset(seed=0)
    action = np.zeros(4, np.float32)
    action[axis] = a
    obs, *_ = env.step(action)
    before = obs["observation"][axis]
    obs, *_ = env.step(action)
    return (obs["observation"][axis] - before) / (0.05 * a)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    env_args.add(ap, urdf_help="another arm description (default: the plugin's)")
    env = env_args.make("fetch_arm_response", ap.parse_args())

    for name, seq in (("+1 x4, -1 x4", [1] * 4 + [-1] * 4), ("+0.2 x3, -0.2 x3", [0.2] * 3 + [-0.2] * 3),
                      ("+0.01 x4, -0.01 x4", [0.01] * 4 + [-0.01] * 4)):
        env.reset(seed=0)
        opening = [env.step(np.array([0, 0, 0, a3], np.float32))[0]["observation"][9] for a3 in seq]
        print(f"finger opening under a[3] {name} (cm): " + " ".join(f"{100 * q:.2f}" for q in opening))
    for a in (1.0, 0.2):
        fractions = [step_fraction(env, axis, a) for axis in range(3)]
        print(f"a step at |a| = {a}: the gripper moves " + ", ".join(
            f"{name} {f:.2f}" for name, f in zip("xyz", fractions)) + " of 0.05 m x a")

    y = move(env, STARTS[0], (0, 1, 0))[:, 1]
    print("full-speed +y from the start pose, y per step (cm):", [round(float(v) * 100, 1) for v in np.diff(y)])
    swings = []
    for start in STARTS:
        for d in itertools.product([-1, 0, 1], repeat=3):
            end = np.array(start) + 0.15 * np.array(d)
            if not any(d) or not (1.1 <= end[0] <= 1.55 and 0.45 <= end[1] <= 1.05 and 0.43 <= end[2] <= 0.85):
                continue
            path = move(env, start, d)
            swings.append(np.abs(path[3:] - path[6]).max())  # how far it goes after the action stops
    swings = np.array(swings)
    print(f"{len(swings)} moves: the gripper moves > 1 cm after stopping in {np.sum(swings > 0.01)}, "
          f"mean {swings.mean() * 100:.2f} cm, worst {swings.max() * 100:.1f} cm")


if __name__ == "__main__":
    main()
