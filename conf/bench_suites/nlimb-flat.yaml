# Chapter 4: N-LIMB against random designs (each with its own controller) at 3M env steps each on
# Flat; N-LIMB's warm-up is 10% of the budget and its final phase on the mode 30%; about an hour of one
# core per N-LIMB seed, 72 CPU-minutes for the baseline. N-LIMB keeps checkpoints over training for
# the universal controller's generalization (thesis figure 4.6):
#   python bench/grammar/generalization.py OUT/hexapod_flat/nlimb/seed0 OUT/hexapod_flat/random_search/seed0
# Results: docs/grammar_results.md.
description: N-LIMB vs random designs on Flat, 3M env steps each.
budget: default
seeds: [0, 1]
overrides: [threads=1, progress=false]
evaluation: {seed: 1000, episodes: 10}
methods:
  nlimb:
    algorithm: coopt
    overrides: [algorithm.warmup_steps=300000, algorithm.mode_steps=900000,
                "keep_checkpoints=[0.05,0.1,0.3,0.6,0.9]"]
  random_search: {algorithm: random_search, seeds: [0], overrides: [algorithm.num_designs=20]}
spaces:
  hexapod_flat:
    space: hexapod_grammar
    sim: mujoco
    overrides: [algorithm.total_steps=3000000]
