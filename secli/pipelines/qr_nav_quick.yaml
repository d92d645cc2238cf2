# Skillset Empowerment on qr_nav, about 5 minutes on a 2-core CPU (the full CPU run is
# qr_nav.yaml).
#
#   secli run pipelines/qr_nav_quick.yaml
#
# Image-native networks (the paper leaves every architecture open; docs/decisions.md): the policy
# and the posteriors read the 12x12x3 image through a 1x1 convolution and a spatial soft-argmax
# (keypoints), so |pi| is a few hundred instead of ~1760 for an MLP over the pixels, and the
# candidates' keypoints come from the env's layered observation without rendering an image.
# The MLP design at paper scale is pipelines/qr_nav_accelerator.yaml.

name: qr_nav_quick
seed: 0

env:
  id: qr_nav
  horizon: 5                    # n (paper appendix D)

method:
  id: skillset_empowerment
  skill_dim: 4                  # d (our choice; the paper's QR figures use d = 4)
  net: keypoint                 # 1x1 conv -> soft-argmax keypoints -> MLP (mlp: over all pixels)
  keypoint_maps: 2              # the policy's feature maps (keypoints)
  posterior_keypoint_maps: 8    # the posteriors': one per corner of the RGB cube at init
  policy_hidden: [16]           # f_pi's MLP over (keypoints, z)
  posterior_hidden: [16]        # q_psi's MLP over its keypoints
  batch: 64                     # B skills per candidate per update
  policy_init_scale: 3.0        # initial actions must cross the +-1/3 move thresholds
  actor_lr_decay: updates       # cosine-decay the actors' rates over train.updates (the default)

train:
  updates: 3000
  checkpoint_every: 500
  keep: 3
  log_every: 100

eval:
  samples: 16384                # keypoint evaluation posterior (eval.posterior_net: auto)
  repeats: 5

stages: [train, eval]
