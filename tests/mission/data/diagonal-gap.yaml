# Test map: two no-fly cells touching only at a corner (two regions), start and end far apart.
name: diagonal-gap
origin: {lat_deg: 63.4305, lon_deg: 10.3951, alt_m: 5.0}
cell_size_m: 25
rows: 4
cols: 5
rotation_deg: -75
altitude_m: 40
start: [0, 0]
end: [3, 4]
targets:
  - {name: shed, cell: [3, 0]}
no_fly: [[1, 3], [2, 4]]
horizon: 30
