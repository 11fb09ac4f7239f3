# AuboReach with random goals (start and goal uniform in the joint range: the harder variant), DDPG+HER against
# A10C10 and A20C20 at the paper's budget (25 epochs x 15 cycles x 2 episodes), under the authors' code's settings
# as its own base (configs/aubo_reach_ddpg_her_authors.yaml: no LayerNorm, 2 x 128, 15 batches per cycle, polyak
# 0.95, 20 test episodes per epoch). The same seeds for every setting.
#
#   aacher sweep configs/sweeps/aubo_reach_random.yaml --jobs 2 [--seeds 3] [--dry-run]
#   aacher report runs/sweeps/aubo_reach_random
name: aubo_reach_random
out_dir: runs/sweeps/aubo_reach_random
bases:
  - {config: ../aubo_reach_ddpg_her_authors.yaml, name: aubo_reach}
set: {env.id: AuboReach, train.agent_threads: 1, train.rollout_threads: 1}  # one core per run: run --jobs N at once
settings:
  DDPG+HER: {agent.id: ddpg_her}
  A10C10: {agent.id: aacher, agent.ensemble: A10C10}
  A20C20: {agent.id: aacher, agent.ensemble: A20C20}
  # Controls. DDPG+HER with A10C10's gradient work: 10 x the batches per cycle (one network pair, 150 updates).
  DDPG+HER-x10: {agent.id: ddpg_her, train.batches_per_cycle: 150}
  # One ensemble at a time: ten critics behind one actor, ten actors before one critic.
  A1C10: {agent.id: aacher, agent.ensemble: A1C10}
  A10C1: {agent.id: aacher, agent.ensemble: A10C1}
  # LayerNorm on its own (the paper's text has it, the authors' code not): the same seeds with it switched on.
  DDPG+HER+LayerNorm: {agent.id: ddpg_her, agent.layernorm: true}
  A10C10+LayerNorm: {agent.id: aacher, agent.ensemble: A10C10, agent.layernorm: true}
seeds: 5
