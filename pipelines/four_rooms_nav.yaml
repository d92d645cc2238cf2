# Skillset Empowerment on the four-rooms navigation domain.
#
#   secli validate pipelines/four_rooms_nav.yaml --print   # the fully resolved config
#   secli validate pipelines/four_rooms_nav.yaml --set train.updates=10 --set env.horizon=8
#
# Any key left out takes its default (secli/config.py holds every default and its range).

name: four_rooms_nav            # run name = run directory name (letters, digits, _ - .)
seed: 0                         # master random seed (>= 0)

env:
  id: four_rooms_nav            # environment id; `secli envs` lists them
  # Every other key overrides a field of the environment's Params:
  horizon: 5                    # skill length n in primitive steps (>= 1)
  room_half: 5.0                # half the side of a room (> 0)
  room_centre: 6.0              # distance from the origin to a room's centre (> 0)
  step_size: 1.0                # distance moved by a full action (> 0)
  start_room: 0                 # room the agent starts in (0..3)

method:
  id: skillset_empowerment      # method id (only skillset_empowerment for now)
  skill_dim: 2                  # dimension of a skill vector z (>= 1)
  policy_hidden: [32]           # hidden layer widths of the policy MLP (each >= 1)
  sigma0: 0.1                   # std of the policy's Gaussian action noise (> 0)
  posterior: candidate          # skillset the posterior is trained on: candidate | current

train:
  updates: 1000                 # number of training updates (>= 0)
  checkpoint_every: 100         # save a checkpoint every this many updates (>= 1)
  keep: 3                       # number of most recent checkpoints kept (>= 1)
  log_every: 10                 # log metrics every this many updates (>= 1)

eval:
  samples: 8192                 # Monte Carlo samples per empowerment estimate (>= 16)
  repeats: 5                    # independent repeats of the estimate, for its spread (>= 1)

visualize:
  skills: 1000                  # number of skills drawn in the plots (>= 1)

hier_policy:
  task: reach_offset            # downstream task of the skill-choosing policy
  iterations: 500               # training iterations of that policy (>= 1)

stages: [train, eval]           # stages to run, in order: train, eval, visualize, hier_policy
