name: bad-map
cell_size_m: ÿþ20
