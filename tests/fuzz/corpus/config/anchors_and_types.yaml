base: &b {id: PointMass}
env: *b
agent: {id: ddpg_her, polyak: .inf, actor_lr: 0x10, noise_eps: ~}
train: {epochs: !!int "3", cycles: [1, 2]}
