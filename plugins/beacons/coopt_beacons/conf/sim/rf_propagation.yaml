name: rf_propagation
# Transmit power P0, distance exponent zeta.
p0: 6.25e-4
zeta: 2.0
# -ln(beta), attenuation per wall (paper: 1.0; "low attenuation" in table 2.2: 0.2).
wall_attenuation: 1.0
# beta itself; overrides wall_attenuation when set.
beta: null
# Receiver noise variance (paper: 1e-4; "high noise": 2.5e-4).
noise_var: 1.0e-4
# Saturation threshold tau.
tau: 1.0
# Distances are clamped below at this (map units).
min_distance: 1.0e-3
# Relaxed mode: skip locations whose largest channel probability is below this (0 = exact).
prune_below: 1.0e-7
