# Run a saved AuboReachFixed policy on an AUBO controller through the bridge. The bridge offers the Simbody env's
# ids, so a policy trained in Simbody with aubo_bridge_sim_train.yaml (same agent section) is accepted unchanged:
#   aacher train configs/aubo_bridge_sim_train.yaml   # -> runs/aubo_bridge_sim_train
# By default the controller is the emulator on 127.0.0.1:
#   build/bin/aubo_emulator --port 0          # prints "listening on 127.0.0.1:PORT"
#   AACHER_AUBO_PORT=PORT aacher eval configs/aubo_bridge_eval.yaml --checkpoint runs/aubo_bridge_sim_train
# For a real arm set env.host/env.port (30004) and read environments/aubo_bridge/README.md first.
seed: 1
run_dir: runs/aubo_bridge_eval
env:
  id: AuboReachFixed
  plugin: aubo_bridge     # simbody_aubo offers the same id: name the one that drives the arm
  host: 127.0.0.1
  port: 0                 # 0: $AACHER_AUBO_PORT, else 30004
  request_timeout_s: 0.2
  speed_fraction: 0.8     # 0.05 * 1.7 rad per 0.1 s (control_period) = 0.85 rad/s must fit 0.8 * 2.5964
  start: home
  dry_run: false
  max_u: 1.7
  reward_type: dense
agent:
  id: aacher
  ensemble: A2C2
  max_u: 1.7
  layernorm: false  # as configs/aubo_reach_*.yaml (docs/results.md, "LayerNorm on AuboReach")
train:
  episodes_per_cycle: 1   # one arm: one episode at a time (the bridge refuses a second instance)
  test_episodes: 5
