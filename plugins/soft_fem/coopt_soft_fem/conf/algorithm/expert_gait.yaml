name: expert_gait
phase_start: 0.0
phase_stop: 180.0
phase_step: "${by_budget:{smoke: 90.0, default: 10.0, paper: 10.0}}"
amplitude: 45.0
mean: 45.0
period: 4.0
design: null
