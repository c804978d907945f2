# The paper's 6x6 setting with a no-fly wall between the start and the eastern
# targets: the drone has to fly around it (designed for mavsurv, not in the paper).
name: nofly-6x6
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
no_fly: [[1, 3], [2, 3], [3, 3], [3, 4], [2, 1]]
horizon: 30
