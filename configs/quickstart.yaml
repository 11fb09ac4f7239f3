# The README's main job: FetchReach (Bullet) with a small AACHER (2 actors, 2 critics, 64 units), 5 epochs of
# the paper's schedule (15 cycles x 2 episodes x 20 batches). About 10 s on 2 cores; test success reaches 1.0.
# polyak 0.95 is the authors' code's target rate per cycle (the paper's 0.01 = polyak 0.99, the agent's
# default, learns more slowly).
seed: 1
run_dir: runs/quickstart
env:
  id: FetchReach
  reward_type: sparse
agent:
  id: aacher
  ensemble: A2C2
  hidden: 64
  polyak: 0.95
train:
  epochs: 5
  cycles: 15
  episodes_per_cycle: 2
  batches_per_cycle: 20
  test_episodes: 10
