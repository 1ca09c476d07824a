# Morphology-aware transformer actor-critic (thesis sections 4.3, 4.7): the grammar spaces' policy.
# The trainer supplies the sizes and the space; the thesis uses d_model 256.
name: morphology_transformer
d_model: "${by_budget:{smoke: 32, default: 64, paper: 256}}"
heads: 4
layers: 1
embed: "${by_budget:{smoke: 16, default: 32, paper: 64}}"
hidden: "${by_budget:{smoke: 32, default: 64, paper: 256}}"
# Terrain height samples read after the foot contacts; null: as many as the task observes (task.height_scan).
terrain_dim: null
# The thesis applies dropout 0.1 after the positional encoding (paper budget); off at the small
# budgets, where the PPO ratio noise it adds (rollout and update see different masks) slows learning.
dropout: "${by_budget:{smoke: 0.0, default: 0.0, paper: 0.1}}"
torso_dim: 8
max_tokens: 64
log_std_init: -0.5
