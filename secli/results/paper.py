"""The paper's Table 1: the figures secli's tables print beside their own, and the domains'
order.  Nothing here imports JAX."""

from __future__ import annotations

OURS = "skillset_empowerment"

# Held-out skillset size in nats, mean ± std over 5 seeds: Table 1 of "Skillset Empowerment"
# (Learning large skillsets in stochastic settings with empowerment); mountain_car and ant are
# figures from the paper's text.  On the QR domains the table's GCRL column is RIG (GCRL in a
# VAE's latent space, appendix F), so those figures sit under "rig".
PAPER: dict[tuple[str, str], tuple[float, float]] = {
    ("four_rooms_nav", OURS): (5.1, 0.3),
    ("four_rooms_nav", "vic"): (0.2, 0.4),
    ("four_rooms_nav", "gcrl"): (0.3, 0.4),
    ("four_rooms_pnp", OURS): (8.7, 0.3),
    ("four_rooms_pnp", "vic"): (-0.1, 0.3),
    ("four_rooms_pnp", "gcrl"): (3.9, 0.6),
    ("qr_nav", OURS): (3.5, 0.1),
    ("qr_nav", "vic"): (-0.4, 0.0),
    ("qr_nav", "rig"): (-0.4, 0.3),
    ("qr_pnp", OURS): (6.0, 0.2),
    ("qr_pnp", "vic"): (-0.6, 0.1),
    ("qr_pnp", "rig"): (-2.6, 5.8),
    ("mountain_car", OURS): (5.3, 0.3),
    ("ant", OURS): (16.8, 1.8),
}
DOMAINS = ("four_rooms_nav", "four_rooms_pnp", "qr_nav", "qr_pnp", "mountain_car", "ant")
"""The paper's domains, in the order its tables list them."""

CEILINGS: dict[str, tuple[float, str]] = {
    "four_rooms_nav": (9.92, "bound"),
    "four_rooms_pnp": (20.24, "bound"),
    "qr_nav": (4.796, "exact"),
    "qr_pnp": (8.884, "exact"),
    "mountain_car": (19.0, "bound"),
}
"""Per domain, in nats: an upper bound on I(Z; S_n) that any skillset of the shipped pipelines'
n steps can reach under the domain's noise, "exact" where a skillset reaches it to within 0.03
nats (docs/ceilings.md derives each; `benchmarks/probes/ceilings.py` computes them).  Ant's
only bound is vacuous, so it has none here."""
