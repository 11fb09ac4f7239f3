# Sim side of sim-to-real: AACHER A2C2 on AuboReachFixed in Simbody, with the same agent section as
# aubo_bridge_eval.yaml so the policy fits the bridge's spaces (obs 8, goal 4, action 4, max_u 1.7).
#   aacher train configs/aubo_bridge_sim_train.yaml
# Running this checkpoint on the bridge needs a host/agent feature that is not there yet: both refuse a
# checkpoint recorded for env 'AuboReachFixed' on 'AuboBridgeReachFixed' (see environments/aubo_bridge/README.md).
# This budget is a smoke run; the paper's budget is configs/aubo_reach_*.yaml.
seed: 1
run_dir: runs/aubo_bridge_sim_train
env:
  id: AuboReachFixed
  max_u: 1.7
  reward_type: dense
agent:
  id: aacher
  ensemble: A2C2
  max_u: 1.7
train:
  epochs: 5
  cycles: 10
  episodes_per_cycle: 2
  batches_per_cycle: 20
  test_episodes: 10
