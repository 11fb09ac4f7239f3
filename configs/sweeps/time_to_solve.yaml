# Time to solve FetchPush on one core: DDPG+HER at baselines' single-worker schedule (as equal_cost.yaml's
# DDPG+HER: 50 cycles x 2 episodes x 40 batches of 256 per epoch, polyak 0.95, no LayerNorm) with the matrix
# products in bf16 (fp32 accumulation; needs avx512_bf16), which makes an update about 1.6x cheaper. 60 epochs
# (6,000 episodes) so the slower seeds have room; the fp32 runs of equal_cost.yaml are its control. Two smaller
# networks (3 layers of 128 and of 64 instead of 256) cost a quarter and a fourteenth of its FLOPs, so at 100
# epochs they still finish sooner. The overlapped schedule collects a cycle's episodes on the second core while
# the first trains (with the actors of the cycle before): on an idle VM it takes an epoch of the 128-wide network
# from 2.9 to 1.7 s.
#
#   aacher sweep configs/sweeps/time_to_solve.yaml --jobs 2 --bases fetch_push
#   aacher sweep configs/sweeps/time_to_solve.yaml --jobs 2 --bases fetch_pick_and_place,fetch_slide \
#     --settings DDPG+HER-bf16-h128
#   aacher report runs/sweeps/time_to_solve --reach 0.5,0.9 --time sim
name: time_to_solve
out_dir: runs/sweeps/time_to_solve
bases:
  - {config: ../fetch_push_ddpg_her.yaml, name: fetch_push}
  - {config: ../fetch_pick_and_place_ddpg_her.yaml, name: fetch_pick_and_place}
  - {config: ../fetch_slide_ddpg_her.yaml, name: fetch_slide}
set: {agent.polyak: 0.95, agent.layernorm: false, train.epochs: 60, train.cycles: 50, train.episodes_per_cycle: 2,
      train.batches_per_cycle: 40, train.test_episodes: 10, train.agent_threads: 1, train.rollout_threads: 1}
settings:
  DDPG+HER-bf16: {agent.matmul: bf16}
  DDPG+HER-bf16-h128: {agent.matmul: bf16, agent.hidden: 128, train.epochs: 100}
  DDPG+HER-bf16-h64: {agent.matmul: bf16, agent.hidden: 64, train.epochs: 100}
  DDPG+HER-bf16-h128-overlapped: {agent.matmul: bf16, agent.hidden: 128, train.epochs: 100, train.schedule: overlapped}
  DDPG+HER-h128-overlapped: {agent.hidden: 128, train.epochs: 100, train.schedule: overlapped}
seeds: 3
