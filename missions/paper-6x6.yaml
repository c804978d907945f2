# The setting of Lee & Cha (2020), Section IV / Table I.  Fig. 2 is not in the
# text; this layout reproduces the paper's optimal per-target rewards (4.7, 4.5,
# 4.1 at actions 3, 5 and 9, destination at action 13) and its optimum of 42.0.
name: paper-6x6
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}  # centre of cell [0, 0]
cell_size_m: 20
rows: 6
cols: 6
rotation_deg: 0
altitude_m: 30
start: [0, 2]
end: [0, 0]
targets:
  - {name: gate, cell: [2, 5]}
  - {name: yard, cell: [4, 5]}
  - {name: tower, cell: [4, 1]}
horizon: 30
