# PSAC on the default navigation task: a forward-only car (it always drives, at 0.3 to 1 m/s) crossing
# cluttered fields of random boxes (easy difficulty: 8 % of the field covered; a pool of 200 maps; half the
# tasks random start/goal pairs at least 4 m apart), a 72-beam lidar read out to 4 m, the paper's reward
# (eq. 4). Used to train the shipped policy (its best_policy.npz; see src/drlplan/data/policies/README.md):
#   drlplan train --config configs/default_task.yaml --run-dir runs/rev40 --set max_minutes=40 --set eval_episodes=500
total_steps: 3000000
max_minutes: 20
seed: 0
torch_threads: 1
numba_threads: 1
sim: {tasks: [clutter], difficulty: easy, task_min_distance: 4.0, lidar_range: 4.0, allow_reverse: false,
      min_speed: 0.3, beams: 72, map_pool_size: 200}
num_envs: 32
parallel: true
bidirectional: true
policy_sync_every: 50
replay_ratio: 0.25
batch_size: 256
buffer_size: 500000
learning_starts: 10000
learning_rate: 0.0005
gamma: 0.99
tau: 0.005
n_step: 3
hidden: [128, 128]
eval_every: 50000
eval_episodes: 200
checkpoint_every: 50000
log_every: 5000
