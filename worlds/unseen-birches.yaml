# An unseen forest for policies trained in `dense` (docs/worlds.md, "Unseen forests"): a bright
# birch wood. Many thin trunks (r 0.02-0.06 m) and few large ones, few branches and leaves, the
# park colour style (grass floor, lighter greens), bright ambient light, few clouds, a sparse
# canopy and a long view. Camera, flight, control and vehicle are dense's (inherited from
# `base: dense`; do not set them here, a dense policy refuses another camera).
#   forestpilot evaluate --world worlds/unseen-birches.yaml --world-seed 1 --pilot expert \
#       --seeds 11-50 --distance 250 --threads 1
name: unseen-birches
base: dense
forest:
  populations:
    - {kind: tree, density_per_m2: 0.13, radius_m: [0.02, 0.06], height_m: [8, 16]}   # birches
    - {kind: tree, density_per_m2: 0.015, radius_m: [0.10, 0.25], height_m: [12, 20]}
    - {kind: branch, density_per_m2: 0.012, radius_m: [0.01, 0.03], height_m: [0.8, 2.8], length_m: [0.5, 1.5]}
    - {kind: foliage, density_per_m2: 0.008, radius_m: [0.3, 0.7], height_m: [0.8, 2.6], length_m: [0.3, 0.6]}
    - {kind: bush, density_per_m2: 0.01, radius_m: [0.3, 0.7], height_m: [0.4, 1.0]}
    - {kind: rock, density_per_m2: 0.002, radius_m: [0.2, 0.5], height_m: [0.2, 0.5]}
appearance: {style: park, ambient: 0.7, cloud_cover: 0.1, canopy_coverage: 0.15, haze_distance_m: 70}
