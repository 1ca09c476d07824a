# Our FEM. mode=reduced loads the cached modular reduction (build: python -m coopt_soft_fem.build_reductions).
name: soft_fem
mode: reduced
mode_tol: 0.0032
hyper_tol: 0.001
# A named reduction instead of the two tolerances: accurate (139 leg modes; 0.15-0.34% node error on the
# 6-s test animations, 4-9x faster than full order; shipped) or null (the thesis's recipe above: 3-9% node
# error, 62-84x faster than full order).
preset: null
dt: 0.01
rayleigh_mass: 0.1
rayleigh_stiffness: 0.1
friction: 1.2
# How each step meets the friction law: newton (solved to 1e-6 of the Coulomb force; a reduced step 10-30x
# closer to the full one) or schedule (one probing solve, 20-130% of the Coulomb force left unmet on a loaded
# leg; 1.5-2.4x faster).
friction_solver: newton
p_max: 90.0
rate: 150.0
control_period: 1.0
pressure_map: {real: [10.0, 90.0], sim: [29.5, 343.5]}
tangent_every: 1
# Element rows in single precision for reduced bases (1.4x faster; auto | single | double).
row_precision: auto
# LegGeometry overrides, e.g. +sim.leg.refine=2 (a finer mesh: 7,776 tets per leg; it holds only up to about
# 250 sim kPa, so pair it with sim.pressure_map={real: [10, 90], sim: [20.61, 240]}). Its reductions do not
# ship; build the recommended one into the cache first (about an hour of CPU, once):
#   python -m coopt_soft_fem.build_reductions --refine 2 --p-max 240 --mode-tol 0.0001 --hyper-tol 0.0005
# and run with sim.mode_tol=0.0001 sim.hyper_tol=0.0005 (869 elements a leg; within 1.4% of full order over
# 20 s on all four test animations, 67-74x faster).
leg: {}
# Shards of a batch of designs, one process each (null: the free cores; one 20-s 6-leg episode costs
# ~3.5-6 s of CPU); sim.executor=inline steps them in this process.
executor: process
workers: "${by_budget:{smoke: 1, default: null, paper: null}}"
