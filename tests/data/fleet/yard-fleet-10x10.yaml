name: yard
description: >-
  A 200 m x 200 m yard (10 x 10 cells of 20 m) patrolled by two drones and one spare
  (test map of the fleet missions: tests/fleet_hand.py plans it by hand).
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
cell_size_m: 20
rows: 10
cols: 10
altitude_m: 20
objective: tour
start: [0, 0]
targets:
  - {name: gate, cell: [2, 2]}
  - {name: shed, cell: [2, 5]}
  - {name: silo, cell: [7, 2]}
  - {name: tank, cell: [7, 7]}
no_fly: [[5, 5], [5, 6]]
fleet:
  drones: 2
  endurance_s: 600
  swap_s: 60
  spares: 1
  base: [0, 1]
  layer_m: 5
