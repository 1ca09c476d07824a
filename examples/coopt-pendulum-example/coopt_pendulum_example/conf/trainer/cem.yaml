name: cem
population: "${by_budget:{smoke: 8, default: 16, paper: 64}}"
elite_fraction: 0.25
init_std: 1.0
