# FetchPush (Bullet, bullet_fetch.so) solved in minutes on two cores: DDPG+HER at baselines' single-worker
# schedule with networks of 3 x 128 (not the paper's 3 x 256) and the overlapped schedule (the next cycle's
# episodes on the second core while the first trains). On the 2-vCPU Zen 5 VM of docs/results.md, "Time to
# solve", it reached 0.9 test success after 2m32s-3m03s of wall time on 3 of 3 seeds (an epoch: about 2.3 s).
seed: 1
run_dir: runs/fetch_push_fast
env:
  id: FetchPush
  reward_type: sparse
  distance_threshold: 0.05
agent:
  id: ddpg_her
  hidden: 128
  layernorm: false
  polyak: 0.95
train:
  epochs: 100
  cycles: 50
  episodes_per_cycle: 2
  batches_per_cycle: 40
  test_episodes: 10
  agent_threads: 1
  rollout_threads: 1
  schedule: overlapped
