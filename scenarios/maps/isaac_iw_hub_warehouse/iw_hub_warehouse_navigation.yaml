image: iw_hub_warehouse_navigation.png
resolution: 0.05
origin: [-11.975, -19.27500114440918, 0.0000]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196