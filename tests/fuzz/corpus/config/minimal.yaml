env:
  id: PointMass
agent:
  id: ddpg_her
