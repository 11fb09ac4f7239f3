# AACHER at DDPG+HER's cost: FetchPush and FetchPickAndPlace as they are now (every env setting at its default:
# the floor, the relative grip command, fetch.urdf), and as the cross-engine check FetchPush on Gymnasium-Robotics'
# own MuJoCo model (set AACHER_GYMNASIUM_FETCH first: configs/mujoco_fetch_push_ddpg_her.yaml), at baselines'
# single-worker Fetch schedule (50 epochs x 50 cycles x 2 episodes, batches of 256, polyak 0.95, no LayerNorm:
# 5,000 episodes), the same seeds for every setting. The settings differ in ensemble and batches per cycle:
#   DDPG+HER    one actor and one critic, 40 batches per cycle: the baseline.
#   A10C10      the paper's ensemble at the same 40 batches: 10 times DDPG+HER's gradient work per episode.
#   A10C10-b4   the same ensemble at 4 batches per cycle: DDPG+HER's gradient FLOPs per episode.
#   A3C3-b13    a small ensemble at 13 batches (3 x 13 = 39 network-batches per cycle, DDPG+HER's 40): each
#               network keeps a third of DDPG+HER's gradient steps where A10C10-b4 keeps a tenth, and the means
#               still average three estimates.
#
#   aacher sweep configs/sweeps/equal_cost.yaml --jobs 2 [--settings A10C10 --seeds 3] [--dry-run]
#   aacher report runs/sweeps/equal_cost --budgets 2500,5000 --reach 0.5,0.9
name: equal_cost
out_dir: runs/sweeps/equal_cost
bases:
  - {config: ../fetch_push_ddpg_her.yaml, name: fetch_push}
  - {config: ../fetch_pick_and_place_ddpg_her.yaml, name: fetch_pick_and_place}
  - {config: ../mujoco_fetch_push_ddpg_her.yaml, name: mujoco_fetch_push}
set: {agent.polyak: 0.95, agent.layernorm: false, train.epochs: 50, train.cycles: 50, train.episodes_per_cycle: 2,
      train.batches_per_cycle: 40, train.test_episodes: 10, train.agent_threads: 1, train.rollout_threads: 1}
settings:
  DDPG+HER: {}
  A10C10: {agent.id: aacher, agent.ensemble: A10C10}
  A10C10-b4: {agent.id: aacher, agent.ensemble: A10C10, train.batches_per_cycle: 4}
  A3C3-b13: {agent.id: aacher, agent.ensemble: A3C3, train.batches_per_cycle: 13}
seeds: 5
