# The locomotion task of the N-LIMB experiments (thesis table 4.1): terrain flat_field (Flat), gaps
# (Gaps) or walls (Walls); control step 1/60 s, at most 1000 steps, torso below 0.08 m ends it.
name: nlimb_locomotion
terrain: flat_field
terrain_params: {}
max_steps: "${by_budget:{smoke: 100, default: 1000, paper: 1000}}"
timestep: 0.004166666666666667
frame_skip: 4
alive_bonus: 0.5
dead_cost: 2.0
progress_weight: 3.8
electricity_cost: 0.01
stall_torque_cost: 0.035
joints_at_limit_cost: 0.2
target_distance: 1000.0
min_height: 0.08
max_abs_pitch: -1.0
reset_noise: 0.1
append_design: false
instability_speed: 1000.0
# Terrain heights at 14 x 10 points around the torso in the observation; null: on for gaps and walls.
height_scan: null
# New gaps or walls for every batch (trainers start one at least once per episode length), drawn
# from the batch's seed: obstacles are resampled during training, as in the thesis.
resample_terrain: true
