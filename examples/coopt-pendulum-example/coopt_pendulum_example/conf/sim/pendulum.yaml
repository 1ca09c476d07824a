name: pendulum
max_torque: 2.0
dt: 0.05
executor: inline
workers: 1
