seed: -1
env:
  id: PointMas
  dimm: 2
agent:
  id: ddpg_her
  hidden: [64, "x"]
train:
  epochs: 1e400
