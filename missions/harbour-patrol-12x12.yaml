name: harbour-patrol-12x12
description: >-
  A 240 m x 240 m harbour basin (12 x 12 cells of 20 m) with five weighted points:
  the fuel pier weighs 3 (it must never stay unwatched for long), the lock gate 2.
  Objective patrol: the loop that minimises the largest weight x time lag; the
  heavy targets are passed several times per loop (docs/patrol.md).
origin: {lat_deg: 53.540307, lon_deg: 9.984567, alt_m: 2.0}
cell_size_m: 20
rows: 12
cols: 12
altitude_m: 25
objective: patrol
start: [0, 0]
targets:
  - {name: fuel-pier, cell: [2, 9], weight: 3}
  - {name: crane, cell: [10, 10]}
  - {name: lock-gate, cell: [6, 2], weight: 2}
  - {name: warehouse, cell: [11, 3]}
  - {name: quay, cell: [5, 6]}
no_fly: [[4, 4], [4, 5], [5, 4], [7, 7], [7, 8], [8, 7], [8, 8], [2, 6], [3, 6]]
