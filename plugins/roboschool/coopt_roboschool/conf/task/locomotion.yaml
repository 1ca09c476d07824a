name: locomotion
# level | incline (5 degrees uphill) | flat_field | gaps | walls
terrain: level
terrain_params: {}
max_steps: 1000
timestep: 0.004125
frame_skip: 4
alive_bonus: 1.0
dead_cost: 1.0
progress_weight: 1.0
electricity_cost: 2.0
stall_torque_cost: 0.1
joints_at_limit_cost: 0.1
target_distance: 1000.0
min_height: null
max_abs_pitch: null
reset_noise: 0.1
append_design: false
instability_speed: 1000.0
# terrain heights around the torso in the observation (N-LIMB's 14 x 10 grid unless scan_x/scan_y given)
height_scan: false
scan_x: null
scan_y: null
# gaps / walls: new obstacles for every batch (at least once per episode length) instead of one layout
resample_terrain: false
