# Sim-to-real, evaluation only: train DDPG+HER on AuboReachFixed in Simbody, and after each epoch run noise-free
# test episodes of the same policy on an AUBO controller through the bridge (same id, same spaces). The
# hardware/* columns of progress.csv and the printed line are the bridge's. Not reproducible (a real arm).
# By default the controller is the emulator on 127.0.0.1 (port 0: $AACHER_AUBO_PORT, else 30004):
#   build/bin/aubo_emulator --port 0                  # prints "listening on 127.0.0.1:PORT"
#   AACHER_AUBO_PORT=PORT aacher train configs/aubo_sim_train_bridge_eval.yaml
# For a real arm set hardware.env.host/port and read environments/aubo_bridge/README.md first (dry_run: true).
seed: 1
run_dir: runs/aubo_sim_train_bridge_eval
env:
  id: AuboReachFixed
  plugin: simbody_aubo    # the bridge offers the same id: each section names its plugin
  max_u: 1.7
  reward_type: dense
agent:
  id: ddpg_her
  max_u: 1.7
  polyak: 0.95
  layernorm: false  # as configs/aubo_reach_*.yaml (docs/results.md, "LayerNorm on AuboReach")
train:
  epochs: 15
  cycles: 15
  episodes_per_cycle: 2
  batches_per_cycle: 20
  test_episodes: 10
hardware:
  env:
    id: AuboReachFixed
    plugin: aubo_bridge
    host: 127.0.0.1
    port: 0
    control_period: 0.1   # the default, as the Simbody env's step (its README says why); = the emulator's --period
    speed_fraction: 0.8   # 0.05 * 1.7 rad per 0.1 s = 0.85 rad/s must fit 0.8 * 2.5964
    start: home
    max_u: 1.7
    reward_type: dense
  evaluate: each_epoch    # each_epoch | end (after the last epoch, into hardware_eval.csv) | never
  test_episodes: 5        # one at a time: one arm
  share: 0.0              # no training episodes on the arm
