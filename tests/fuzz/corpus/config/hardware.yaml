seed: 7
env:
  id: PointMass
agent:
  id: ddpg_her
hardware:
  env: {id: PointMass, plugin: pointmass}
  evaluate: end
  test_episodes: 2
  share: 0.5
  max_failed_episodes: 1
