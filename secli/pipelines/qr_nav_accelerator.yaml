# Skillset Empowerment on qr_nav with the MLP over all 432 pixels (paper-scale sizes, for
# accelerators: about 3 s per update on a 2-core CPU). The CPU pipeline is qr_nav.yaml.
#
#   secli run pipelines/qr_nav_accelerator.yaml
#
# Keys left out take their defaults (secli/config/); docs/decisions.md explains each choice the
# paper leaves open.  Never trained to its length on a CPU; the same MLP design at a CPU size
# read 1.24 nats after 30.6 minutes (docs/experiments/qr_results.md).

name: qr_nav_accelerator
seed: 0

env:
  id: qr_nav
  horizon: 5                    # n (paper appendix D)

method:
  id: skillset_empowerment
  skill_dim: 4                  # d (our choice; the paper's QR figures use d = 4)
  net: mlp                      # an MLP over the normalised pixels (keypoint: see qr_nav.yaml)
  policy_hidden: [4]           # f_pi hidden widths (the paper gives no size)
  batch: 128                     # B skills per candidate per update
  policy_init_scale: 3.0        # initial actions must cross the +-1/3 move thresholds
  policy_skill_gain: 10.0       # z is 4 of 436 inputs: weight it like the pixels at init (docs/decisions.md)
  posterior_hidden: [64]        # 432-pixel input; one hidden layer

train:
  updates: 50000
  checkpoint_every: 5000
  keep: 3
  log_every: 100

eval:
  samples: 16384                # keypoint evaluation posterior (eval.posterior_net: auto), as every QR pipeline
  repeats: 5

stages: [train, eval]
