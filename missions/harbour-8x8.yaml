# A grid turned 30 degrees clockwise along a quay, one target given by
# latitude/longitude (snapped to the nearest cell centre) and a no-fly strip
# over the water basin.  Designed for mavsurv.
name: harbour-8x8
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488.0}  # centre of cell [0, 0]
cell_size_m: 15
rows: 8
cols: 8
rotation_deg: 30
altitude_m: 25
start: [0, 0]
end: [7, 0]
targets:
  - {name: crane, cell: [1, 6]}
  - {name: pier, cell: [6, 6]}
  - {name: warehouse, cell: [3, 2]}
  - {name: lighthouse, lat_deg: 47.397884, lon_deg: 8.547298}   # snaps to cell [5, 7]
no_fly: [[2, 4], [3, 4], [4, 4], [5, 4], [4, 3]]
horizon: 36
