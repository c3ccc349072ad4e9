image: warehouse.pgm
mode: trinary
resolution: 0.05
origin: [-9.99, -32, 0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.25
