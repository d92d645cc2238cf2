name: four_rooms_nav_quick
seed: 0
env:
  id: four_rooms_nav
  horizon: 5
  room_half: 5.0
  room_centre: 6.0
  step_size: 1.0
  start_room: 0
method:
  id: skillset_empowerment
  skill_dim: 2
  policy_hidden: [32]
  policy_init_scale: 1.0
  policy_skill_gain: 1.0
  sigma0: 0.1
  net: mlp
  keypoint_maps: 2
  keypoint_sharpness: 10.0
  posterior_keypoint_maps: 8
  posterior: candidate
  posterior_hidden: [64, 64]
  posterior_lr: 0.001
  posterior_steps: 2
  candidate_steps: 2
  candidate_fit: head
  candidate_lr: 0.01
  warm_start_samples: 4096
  batch: 64
  perturb_std: 0.05
  coordinates_per_update: 0
  phi_perturb_std: 0.1
  phi_init: 0.0
  phi_bound: 2.0
  actor_hidden: [32]
  actor_lr: 0.0001
  phi_actor_lr: 0.0001
  actor_lr_decay: updates
  actor_lr_floor: 0.1
  critic: linear
  critic_rate: 0.2
  critic_hidden: [16]
  critic_lr: 0.01
  critic_steps: 5
  candidate_chunk: 256
  normalizer_samples: 1024
train:
  updates: 5000
  checkpoint_every: 500
  keep: 3
  log_every: 100
  minutes: 0.0
  tensorboard: false
  devices: 1
eval:
  samples: 8192
  repeats: 5
  posterior_net: auto
  keypoint_maps: 8
visualize:
  skills: 1000
hier_policy:
  task: reach_offset
  iterations: 80
  skills_per_episode: 4
  num_envs: 64
  rollout_skills: 8
  learning_rate: 0.001
  epochs: 4
  minibatches: 4
  hidden: [64, 64]
  entropy_coef: 0.0
  init_log_std: -1.0
  eval_episodes: 1000
stages: [train, eval]
