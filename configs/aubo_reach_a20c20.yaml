# AuboReach (AUBO-i5 in Simbody), AACHER A20C20 (20 actors, 20 critics), with the paper's settings (section IV): the agent's
# defaults are the paper's (lr 0.001, target rate 0.01, gamma 0.98, noise 0.2, batch 256, buffer 1e6, k = 4,
# 3 x 256) but for LayerNorm, off here as in the authors' code: with it AuboReach learned worse over 5 seeds
# (docs/results.md, "LayerNorm on AuboReach"; layernorm: true is the paper's text); max_u 1.7 as in
# the authors' AuboReach code, for the env's action bound and the actor.
seed: 1
run_dir: runs/aubo_reach_a20c20
env:
  id: AuboReachFixed   # the paper trained on the fixed goal [-0.503, 0.605, -1.676, 1.391] (section IV-C)
  plugin: simbody_aubo  # the bridge (aubo_bridge) offers the same id: the host makes the config choose
  max_u: 1.7
  reward_type: dense
agent:
  id: aacher
  ensemble: A20C20
  max_u: 1.7
  layernorm: false
train:
  epochs: 25
  cycles: 15
  episodes_per_cycle: 2
  batches_per_cycle: 20
  test_episodes: 20  # 10 rollouts x 2 envs per epoch, as the authors' code
