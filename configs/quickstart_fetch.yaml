# A first Fetch run: FetchReach (Bullet) with a small AACHER (2 actors, 2 critics, 64 units), 3 epochs.
# FetchReach is the easy task: DDPG+HER and AACHER both solve it within a few paper-schedule epochs.
seed: 1
run_dir: runs/quickstart_fetch
env:
  id: FetchReach
  reward_type: sparse
agent:
  id: aacher
  ensemble: A2C2
  hidden: 64
train:
  epochs: 3
  cycles: 10
  episodes_per_cycle: 2
  batches_per_cycle: 20
  test_episodes: 10
