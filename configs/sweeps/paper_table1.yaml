# The paper's Table 1 (section IV): five envs x {DDPG+HER, A10C10, A20C20}, 20 seeds, the paper's budget (25 epochs
# x 15 cycles x 2 episodes, 20 batches per cycle), as set by each base config.
#
#   aacher sweep configs/sweeps/paper_table1.yaml --jobs 2 [--seeds 3] [--dry-run]
#   aacher report runs/sweeps/paper_table1          # summary.csv, summary.md (Table 1 layout), plot_<env>.png
#
# The sweep file format, the run folders and the report: docs/sweeps.md.
name: paper_table1
out_dir: runs/sweeps/paper_table1
bases:  # DDPG+HER configs (the agent keys both agents accept); folders named by env
  - {config: ../aubo_reach_ddpg_her.yaml, name: aubo_reach}
  - {config: ../fetch_reach_ddpg_her.yaml, name: fetch_reach}
  - {config: ../fetch_push_ddpg_her.yaml, name: fetch_push}
  - {config: ../fetch_slide_ddpg_her.yaml, name: fetch_slide}
  - {config: ../fetch_pick_and_place_ddpg_her.yaml, name: fetch_pick_and_place}
# polyak 0.95: the authors' code's target rate per cycle. With the paper's "0.01" (polyak 0.99) neither FetchReach
# nor AuboReach learned in our runs (docs/results.md); the authors ran their code, so we follow it here.
# LayerNorm on: the paper's text (the AuboReach base configs switch it off).
set: {agent.polyak: 0.95, agent.layernorm: true, train.agent_threads: 1, train.rollout_threads: 1}  # one core per run
settings:
  DDPG+HER: {agent.id: ddpg_her}
  A10C10: {agent.id: aacher, agent.ensemble: A10C10}
  A20C20: {agent.id: aacher, agent.ensemble: A20C20}
seeds: 20
reference: ../paper/table1.yaml  # the paper's numbers beside `aacher report`'s cells, at their epoch and budget
