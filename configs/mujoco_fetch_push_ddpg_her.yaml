# MujocoFetchPush (plugins/mujoco_fetch, mujoco_fetch.so): FetchPush on Gymnasium-Robotics' own push.xml in
# MuJoCo, stepped as its Python env steps it. The model is not part of this project: fetch Gymnasium-Robotics and
# name its gymnasium_robotics/envs/assets/fetch folder in AACHER_GYMNASIUM_FETCH (or add env.assets: DIR).
# Agent: DDPG+HER with the same settings and schedule as configs/fetch_push_ddpg_her.yaml, so the two engines can
# be held side by side (configs/sweeps/equal_cost.yaml runs both at baselines' single-worker schedule).
seed: 1
run_dir: runs/mujoco_fetch_push_ddpg_her
env:
  id: MujocoFetchPush
  reward_type: sparse
  distance_threshold: 0.05
agent:
  id: ddpg_her
train:
  epochs: 25
  cycles: 15
  episodes_per_cycle: 2
  batches_per_cycle: 20
  test_episodes: 20
