# Test map: rotated grid in the southern/western hemispheres (negative lat and lon),
# an L-shaped no-fly region and a single no-fly cell.
name: rotated-nofly
origin: {lat_deg: -22.9068467, lon_deg: -43.1728965, alt_m: 11.5}
cell_size_m: 15
rows: 6
cols: 8
rotation_deg: 30
altitude_m: 25
start: [0, 0]
end: [5, 7]
targets:
  - {name: pier, cell: [4, 1]}
  - {name: mast, cell: [1, 6]}
no_fly: [[2, 2], [2, 3], [3, 3], [1, 4]]
horizon: 40
