# Skillset Empowerment on a user environment defined in examples/drift_arena.py (not one of the
# paper's domains), sized for a 2-core CPU (minutes; docs/environments.md):
#
#   PYTHONPATH=examples secli run examples/drift_arena.yaml
#
# The same budget for a baseline (docs/compare-methods.md): `--set method.id=vic` trains VIC with
# its own defaults for the same train.minutes, in checkpoints/drift_arena_vic/seed-0/.

name: drift_arena
seed: 0

env:
  id: drift_arena:DriftArena    # module:Class; the module must be importable (PYTHONPATH)
  horizon: 8                    # the other keys are DriftArena.Params fields
  wind: 0.02

method:
  id: skillset_empowerment
  skill_dim: 2                  # skills target the puck's (x, y)
  policy_hidden: [32]           # f_pi: (s, z) 6 -> 32 tanh -> 2
  batch: 64
  actor_lr: 3.0e-4

train:
  updates: 3000                 # Skillset Empowerment's length (its actor rates decay over it)
  minutes: 3                    # the budget a switched-in method gets (3000 updates: ~2.5 min)
  checkpoint_every: 500
  log_every: 100

eval:
  samples: 8192
  repeats: 3

visualize:
  skills: 1000

stages: [train, eval, visualize]
