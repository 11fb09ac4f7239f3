#set agent.polyak=0.9
#set train.epochs=3
#set seed=4
env: {id: PointMass, plugin: pointmass, dim: 3}
agent: {id: ddpg_her, plugin: ddpg_her, max_u: 1.0, layernorm: false}
train: {epochs: 2, cycles: 1, checkpoint_every: 0, save_replay: false}
