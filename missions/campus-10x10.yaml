# A larger area: 10x10 cells of 25 m with five targets and a no-fly block
# (a building) in the middle.  2^5 masks x 100 cells x 40 steps = 128,000 states.
name: campus-10x10
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}  # centre of cell [0, 0]
cell_size_m: 25
rows: 10
cols: 10
rotation_deg: 0
altitude_m: 40
start: [0, 0]
end: [0, 9]
targets:
  - {name: library, cell: [8, 1]}
  - {name: lab, cell: [9, 8]}
  - {name: gym, cell: [5, 6]}
  - {name: parking, cell: [2, 4]}
  - {name: dorm, cell: [6, 2]}
no_fly: [[4, 4], [4, 5], [5, 4], [5, 5], [6, 4], [6, 5]]
horizon: 40
