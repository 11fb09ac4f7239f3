# The README's main job: a short AACHER run on the plain-C point-mass plugin (about a minute on 2 cores).
seed: 1
run_dir: runs/quickstart
env:
  id: PointMass
  dim: 2
agent:
  id: aacher
  ensemble: A3C3
  hidden: 64
train:
  epochs: 5
  cycles: 10
  episodes_per_cycle: 2
  batches_per_cycle: 20
  test_episodes: 10
