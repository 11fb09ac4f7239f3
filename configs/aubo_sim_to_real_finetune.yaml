# Sim-to-real fine-tuning with a mixed replay: per cycle 1 of the 4 training episodes (share 0.25) runs on an AUBO
# controller through the bridge, the other 3 on Simbody instances; all go into the same replay buffer, and the
# policy is tested on both after each epoch (test/* on Simbody, hardware/* on the bridge). Not reproducible.
# By default the controller is the emulator on 127.0.0.1 (port 0: $AACHER_AUBO_PORT, else 30004):
#   build/bin/aubo_emulator --port 0                  # prints "listening on 127.0.0.1:PORT"
#   AACHER_AUBO_PORT=PORT aacher train configs/aubo_sim_to_real_finetune.yaml
# On a real arm every exploring episode moves it with exploration noise: start with dry_run: true, watch it, keep a
# hand on the e-stop, and read environments/aubo_bridge/README.md first.
seed: 1
run_dir: runs/aubo_sim_to_real_finetune
env:
  id: AuboReachFixed
  plugin: simbody_aubo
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
  episodes_per_cycle: 4   # 3 in Simbody (stepped together), 1 on the arm (after them)
  batches_per_cycle: 20
  test_episodes: 8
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
  evaluate: each_epoch
  test_episodes: 3
  share: 0.25             # round(0.25 x 4) = 1 episode per cycle on the arm
