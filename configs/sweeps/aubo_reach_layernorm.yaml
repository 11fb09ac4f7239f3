# LayerNorm on its own on AuboReach with random goals, with the paper's networks (3 x 256, 20 batches per cycle:
# configs/aubo_reach_ddpg_her.yaml) at the paper's budget (25 epochs x 15 cycles x 2 episodes), polyak 0.95,
# DDPG+HER with and without LayerNorm, the same seeds for both. aubo_reach_random.yaml has the same pair (and
# A10C10's) with the authors' networks (2 x 128, 15 batches).
#
#   aacher sweep configs/sweeps/aubo_reach_layernorm.yaml --jobs 2
#   aacher report runs/sweeps/aubo_reach_layernorm --epoch 24 --window 15-24
name: aubo_reach_layernorm
out_dir: runs/sweeps/aubo_reach_layernorm
bases:
  - {config: ../aubo_reach_ddpg_her.yaml, name: aubo_reach}
set: {env.id: AuboReach, agent.polyak: 0.95, train.agent_threads: 1, train.rollout_threads: 1}
settings:
  layernorm: {agent.layernorm: true}
  no_layernorm: {agent.layernorm: false}
seeds: 5
