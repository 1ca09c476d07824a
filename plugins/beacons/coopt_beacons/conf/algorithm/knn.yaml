name: knn
# dense | sparse | path/to/best.json (e.g. a learned allocation) | [ints]
allocation: dense
database: '${by_budget:{smoke: 2000, default: 20000, paper: 100000}}'
ks: [1, 5, 10, 20]
features: log
