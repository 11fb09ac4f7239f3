# AuboReach over actor/critic combinations (the paper's Fig. "Plots": AACHER settings against DDPG+HER; its text
# names A10C10 and A20C20 as the best and uses A2C3 only to explain the naming, so the smaller ones here are our
# choice of the "various instances"), 20 seeds at the paper's budget, as in configs/aubo_reach_ddpg_her.yaml.
#
#   aacher sweep configs/sweeps/aubo_reach_adcp.yaml --jobs 2 [--seeds 3] [--dry-run]
#   aacher report runs/sweeps/aubo_reach_adcp
#
# The sweep file format, the run folders and the report: docs/sweeps.md.
name: aubo_reach_adcp
out_dir: runs/sweeps/aubo_reach_adcp
bases:
  - {config: ../aubo_reach_ddpg_her.yaml, name: aubo_reach}
# polyak 0.95: the authors' code's target rate per cycle. With the paper's "0.01" (polyak 0.99) neither FetchReach
# nor AuboReach learned in our runs (docs/results.md); the authors ran their code, so we follow it here.
# LayerNorm on: the paper's text (the base config switches it off).
set: {agent.polyak: 0.95, agent.layernorm: true, train.agent_threads: 1, train.rollout_threads: 1}  # one core per run
settings:
  DDPG+HER: {agent.id: ddpg_her}
  A1C3: {agent.id: aacher, agent.ensemble: A1C3}
  A3C1: {agent.id: aacher, agent.ensemble: A3C1}
  A3C3: {agent.id: aacher, agent.ensemble: A3C3}
  A5C5: {agent.id: aacher, agent.ensemble: A5C5}
  A10C10: {agent.id: aacher, agent.ensemble: A10C10}
  A20C20: {agent.id: aacher, agent.ensemble: A20C20}
seeds: 20
reference: ../paper/table1.yaml  # the paper's numbers beside `aacher report`'s cells, at their epoch and budget
