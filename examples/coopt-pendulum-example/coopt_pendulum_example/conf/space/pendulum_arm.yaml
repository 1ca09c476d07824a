name: pendulum_arm
max_length: 1.5
max_mass: 2.0
