name: beacon_grid
# A built-in floor plan (office, warehouse, atrium) or the path of a map file in the paper's format.
map: office
# Number of channels C (the paper uses 4, 8 and 16).
channels: 8
# [nx, ny] to override the map file's candidate grid; null keeps it (25 x 25 in the built-in maps).
grid: null
