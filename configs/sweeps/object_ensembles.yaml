# AACHER against DDPG+HER where DDPG+HER learns: FetchPush and FetchPickAndPlace at baselines' single-worker Fetch
# schedule (50 epochs x 50 cycles x 2 episodes, 40 batches of 256 per cycle, polyak 0.95, no LayerNorm: 5,000
# episodes, 100,000 updates per network pair), the same seeds for every setting. On Push DDPG+HER reaches 0.5 test
# success at this schedule on every seed (push_layernorm.yaml; its no_layernorm runs are this file's DDPG+HER
# cell). Every run here uses the tasks as they were when the first ones ran, so that new seeds compare with the
# published ones: the upper-arm roll at 100 N m (robots/fetch/fetch_roll100.urdf), the accumulated grip command and
# no floor.
#
#   aacher sweep configs/sweeps/object_ensembles.yaml --jobs 2 [--seeds 3] [--dry-run]
#   aacher report runs/sweeps/object_ensembles --reach 0.5,0.9 --budgets 750,2500,5000
name: object_ensembles
out_dir: runs/sweeps/object_ensembles
bases:
  - {config: ../fetch_push_ddpg_her.yaml, name: fetch_push}
  - {config: ../fetch_pick_and_place_ddpg_her.yaml, name: fetch_pick_and_place}
set: {agent.polyak: 0.95, agent.layernorm: false, train.epochs: 50, train.cycles: 50, train.episodes_per_cycle: 2,
      train.batches_per_cycle: 40, train.test_episodes: 10, train.agent_threads: 1, train.rollout_threads: 1,
      env.urdf: robots/fetch/fetch_roll100.urdf, env.grip_command: accumulated, env.floor: false}
settings:
  DDPG+HER: {}
  A10C10: {agent.id: aacher, agent.ensemble: A10C10}
  # The control: DDPG+HER with A10C10's gradient work, 10 x the batches per cycle (one network pair).
  DDPG+HER-x10: {train.batches_per_cycle: 400}
  A20C20: {agent.id: aacher, agent.ensemble: A20C20}
seeds: 3
