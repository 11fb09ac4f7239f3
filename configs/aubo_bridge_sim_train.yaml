# Sim side of sim-to-real: AACHER A2C2 on AuboReachFixed in Simbody, with the same agent section as
# aubo_bridge_eval.yaml so the policy fits the bridge's spaces (obs 8, goal 4, action 4, max_u 1.7).
#   aacher train configs/aubo_bridge_sim_train.yaml
# Then on the bridge (same env id, so the checkpoint is accepted):
#   AACHER_AUBO_PORT=PORT aacher eval configs/aubo_bridge_eval.yaml --checkpoint runs/aubo_bridge_sim_train
# This budget is a smoke run; the paper's budget is configs/aubo_reach_*.yaml.
seed: 1
run_dir: runs/aubo_bridge_sim_train
env:
  id: AuboReachFixed
  plugin: simbody_aubo
  max_u: 1.7
  reward_type: dense
agent:
  id: aacher
  ensemble: A2C2
  max_u: 1.7
  layernorm: false  # as configs/aubo_reach_*.yaml (docs/results.md, "LayerNorm on AuboReach")
train:
  epochs: 5
  cycles: 10
  episodes_per_cycle: 2
  batches_per_cycle: 20
  test_episodes: 10
