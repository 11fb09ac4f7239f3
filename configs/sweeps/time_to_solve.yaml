# Time to solve FetchPush (and PickAndPlace, Slide) on the 2-core VM: DDPG+HER at baselines' single-worker
# schedule (as equal_cost.yaml's DDPG+HER: 50 cycles x 2 episodes x 40 batches of 256 per epoch, polyak 0.95, no
# LayerNorm), the task at its defaults, seeds 1-3; the fp32 runs of equal_cost.yaml are its control. The settings
# change the cost of an update and what runs beside it: bf16 products (fp32 accumulation; needs avx512_bf16, an
# update about 1.6x cheaper), networks of 3 x 128 instead of 3 x 256 (a quarter of the FLOPs; 100 epochs, as they
# finish sooner), and the overlapped schedule (a cycle's episodes on the second core while the first trains, with
# the actors of the cycle before). configs/fetch_push_fast.yaml is DDPG+HER-h128-overlapped as one config.
#
#   aacher sweep configs/sweeps/time_to_solve.yaml --jobs 2 --bases fetch_push
#   aacher sweep configs/sweeps/time_to_solve.yaml --jobs 2 --bases fetch_pick_and_place,fetch_slide \
#     --settings DDPG+HER-bf16-h128
#   aacher report runs/sweeps/time_to_solve --reach 0.5,0.9 --minutes 1,2,4 --time sim --per-run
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
  DDPG+HER-bf16-h128-overlapped: {agent.matmul: bf16, agent.hidden: 128, train.epochs: 100, train.schedule: overlapped}
  DDPG+HER-h128-overlapped: {agent.hidden: 128, train.epochs: 100, train.schedule: overlapped}
seeds: 3
