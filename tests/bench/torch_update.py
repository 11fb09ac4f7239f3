#!/usr/bin/python3
"""The learner's update written in PyTorch, as a peer to bench_update's BM_Update rows.

The same computation: D actors and P critics of 3 x 256 with LayerNorm (Linear -> LayerNorm -> ReLU), Push sizes
(obs 25, goal 3, action 4), batch 256; the actors' outputs averaged, the critics' outputs averaged; the critic
target from the target networks, one critic loss and one actor loss (critics held fixed, L2 on the mean action),
one Adam over all critics and one over all actors. Inputs are random (HER sampling is not part of it).

    apt-get install python3-torch libopenblas0-pthread   # Debian's PyTorch and OpenBLAS (optional: skipped without)
    /usr/bin/python3 tests/bench/torch_update.py [--threads 1] [--seconds 5]   # Debian's python3, with its torch

Prints the rate of one 256 x 256 x 256 product and the mean time per update for A1C1 and A10C10, to set beside
`bench_update`'s rows in the same session. Debian's torch calls whatever libblas.so.3 is installed: without
OpenBLAS that is the reference BLAS, a few GFLOP/s, and the comparison says nothing about PyTorch.
"""
import argparse
import sys
import time

try:
    import torch
    import torch.nn as nn
except ImportError:
    print("torch_update.py: PyTorch is not installed (apt-get install python3-torch); skipped")
    sys.exit(0)

OBS, GOAL, ACT, BATCH, HIDDEN, LAYERS = 25, 3, 4, 256, 256, 3
GAMMA, MAX_U, L2 = 0.98, 1.0, 1.0


def mlp(inp, out):
    layers, width = [], inp
    for _ in range(LAYERS):
        layers += [nn.Linear(width, HIDDEN), nn.LayerNorm(HIDDEN), nn.ReLU()]
        width = HIDDEN
    layers.append(nn.Linear(width, out))
    return nn.Sequential(*layers)


class Ensemble(nn.Module):
    def __init__(self, members, inp, out):
        super().__init__()
        self.nets = nn.ModuleList(mlp(inp, out) for _ in range(members))

    def forward(self, x):
        return torch.stack([net(x) for net in self.nets]).mean(0)


def make(members):
    actors, critics = Ensemble(members, OBS + GOAL, ACT), Ensemble(members, OBS + GOAL + ACT, 1)
    target_actors, target_critics = Ensemble(members, OBS + GOAL, ACT), Ensemble(members, OBS + GOAL + ACT, 1)
    target_actors.load_state_dict(actors.state_dict())
    target_critics.load_state_dict(critics.state_dict())
    return actors, critics, target_actors, target_critics


def update(nets, opt_a, opt_c, og, og2, u, r):
    actors, critics, target_actors, target_critics = nets
    with torch.no_grad():
        u2 = MAX_U * torch.tanh(target_actors(og2))
        y = (r + GAMMA * target_critics(torch.cat([og2, u2 / MAX_U], 1))).clamp(-1.0 / (1.0 - GAMMA), 0.0)
    critic_loss = ((y - critics(torch.cat([og, u / MAX_U], 1))) ** 2).mean()
    pi = MAX_U * torch.tanh(actors(og))
    actor_loss = -critics(torch.cat([og, pi / MAX_U], 1)).mean() + L2 * ((pi / MAX_U) ** 2).mean()
    opt_c.zero_grad()
    critic_loss.backward()
    opt_a.zero_grad()
    for p in critics.parameters():  # the actor loss must not train the critics
        p.requires_grad_(False)
    actor_loss.backward()
    for p in critics.parameters():
        p.requires_grad_(True)
    opt_c.step()
    opt_a.step()


def bench(members, seconds):
    torch.manual_seed(1)
    nets = make(members)
    opt_a = torch.optim.Adam(nets[0].parameters(), lr=1e-3)
    opt_c = torch.optim.Adam(nets[1].parameters(), lr=1e-3)
    og, og2 = torch.randn(BATCH, OBS + GOAL), torch.randn(BATCH, OBS + GOAL)
    u, r = torch.rand(BATCH, ACT) * 2 - 1, -(torch.rand(BATCH, 1) < 0.5).float()
    return seconds_per_call(lambda: update(nets, opt_a, opt_c, og, og2, u, r), seconds)


def gemm_gflops(seconds=0.5):
    a, b = torch.randn(HIDDEN, HIDDEN), torch.randn(HIDDEN, HIDDEN)
    return 2 * HIDDEN**3 / seconds_per_call(lambda: a @ b, seconds) / 1e9


def seconds_per_call(fn, seconds):
    """Mean wall time of fn() over at least `seconds` and 3 calls, after 3 warm-up calls."""
    for _ in range(3):
        fn()
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds or n < 3:
        fn()
        n += 1
    return (time.perf_counter() - start) / n


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=5.0)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    print(f"PyTorch {torch.__version__}, {args.threads} thread(s), "
          f"product {HIDDEN}^3: {gemm_gflops():.0f} GFLOP/s")
    for members in (1, 10):
        print(f"A{members}C{members}: {bench(members, args.seconds) * 1e3:.1f} ms per update")


if __name__ == "__main__":
    main()
