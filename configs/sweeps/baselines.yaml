# DDPG+HER in baselines' 19-worker Fetch regime, as one process per run (configs/baselines/*.yaml: 50 epochs x 50
# cycles x 38 episodes, 40 batches of 4864 per cycle; each file's comments give each number's source), 3 seeds per
# task. Each run uses both cores of a 2-core machine (agent_threads and rollout_threads 2), so run one at a time.
# Targets (baselines' published MuJoCo curves): FetchPush >= 0.9 test success, FetchPickAndPlace >= 0.7,
# FetchSlide >= 0.4.
#
#   aacher sweep configs/sweeps/baselines.yaml --jobs 1 [--bases fetch_slide] [--seeds 1]
#   aacher report runs/sweeps/baselines --reach 0.4,0.5,0.7,0.9
name: baselines
out_dir: runs/sweeps/baselines
bases:
  - {config: ../baselines/fetch_push.yaml, name: fetch_push}
  - {config: ../baselines/fetch_pick_and_place.yaml, name: fetch_pick_and_place}
  - {config: ../baselines/fetch_slide.yaml, name: fetch_slide}
settings:
  DDPG+HER: {}
seeds: 3
