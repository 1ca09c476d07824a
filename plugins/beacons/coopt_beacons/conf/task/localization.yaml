name: localization
# Test grid spacing in file units (paper: every 4 units from 1, i.e. 250 x 175 on a 1000 x 700 map).
# Smaller budgets use a sparser grid; summary.json says which was used.
test_spacing: '${by_budget:{smoke: 50.0, default: 20.0, paper: 4.0}}'
samples_per_location: '${by_budget:{smoke: 20, default: 100, paper: 100}}'
worst_case_block: 20
failure_thresholds: [0.1, 0.2]
