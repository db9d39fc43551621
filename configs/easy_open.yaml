# A small, easy task for smoke tests: open fields, easy difficulty, small networks.
#   drlplan train --config configs/easy_open.yaml --run-dir runs/easy_open
total_steps: 40000
seed: 0
sim: {tasks: [open], difficulty: easy, map_pool_size: 4, max_steps: 200}
num_envs: 16
parallel: false
bidirectional: true
replay_ratio: 0.25
batch_size: 64
learning_starts: 2000
learning_rate: 0.001
n_step: 3
hidden: [64, 64]
eval_every: 10000
eval_episodes: 100
checkpoint_every: 10000
log_every: 2000
