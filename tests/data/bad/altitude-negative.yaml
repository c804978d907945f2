name: bad-map
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}
cell_size_m: 20
rows: 6
cols: 6
altitude_m: -50
start: [0, 2]
end: [0, 0]
targets:
  - {name: gate, cell: [2, 5]}
  - {name: yard, cell: [4, 5]}
horizon: 30
