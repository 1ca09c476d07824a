name: fixed_allocation
# dense (like the paper's A, 544 of 625 beacons) | sparse (like B, 180) | path/to/best.json | [ints]
allocation: dense
iterations: '${by_budget:{smoke: 600, default: 4000, paper: 1100000}}'
batch_size: '${by_budget:{smoke: 200, default: 500, paper: 1000}}'
chunk: '${by_budget:{smoke: 50, default: 100, paper: 1000}}'
# The paper: SGD, lr 0.01, momentum 0.9, 0.001 for the last 100k of 1100k iterations. Short budgets use
# Adam, which learns both the network and the allocation in a few thousand iterations.
optimizer: '${by_budget:{smoke: adam, default: adam, paper: sgd}}'
lr: '${by_budget:{smoke: 0.001, default: 0.001, paper: 0.01}}'
momentum: 0.9
lr_final: '${by_budget:{smoke: 0.0001, default: 0.0001, paper: 0.001}}'
lr_drop_at: 1000000
schedule_length: 1100000
knn: false
knn_database: '${by_budget:{smoke: 2000, default: 20000, paper: 100000}}'
knn_ks: [1, 5, 10, 20]
knn_features: log
# null = the run's device (the top-level `device`); or auto, cpu, cuda, cuda:N for this component alone
device: null
