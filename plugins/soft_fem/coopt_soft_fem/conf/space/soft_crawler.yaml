# 8 slots x {empty, regulator 1-3}, 3-6 legs; symmetry identifies regulator relabelings (6,972 of 41,202).
name: soft_crawler
min_legs: 3
max_legs: 6
symmetry: true
