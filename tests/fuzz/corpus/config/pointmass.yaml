seed: 1
run_dir: runs/pointmass
env:
  id: PointMass
  dim: 2
agent:
  id: ddpg_her
  hidden: 64
  layers: 2
  batch_size: 128
  polyak: 0.95
train:
  epochs: 15
  cycles: 10
  episodes_per_cycle: 2
  batches_per_cycle: 20
  test_episodes: 10
