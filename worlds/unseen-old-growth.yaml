# An unseen forest for policies trained in `dense` (docs/worlds.md, "Unseen forests"): a dim old
# growth. Fewer but thick trunks (r 0.3-0.6 m) of low trees whose wide crowns start at 4.4-7.7 m,
# more low branches and leafy blobs per tree, young thin trees and bushes between them, an almost
# closed canopy, dim ambient light, overcast sky and strong haze (63% at 20 m, drawn to 40 m;
# dense 28-45 m).
# Camera, flight, control and vehicle are dense's (inherited from `base: dense`; do not set them
# here, a dense policy refuses another camera).
#   forestpilot evaluate --world worlds/unseen-old-growth.yaml --world-seed 1 --pilot expert \
#       --seeds 11-50 --distance 250 --threads 1
name: unseen-old-growth
base: dense
forest:
  populations:
    - {kind: tree, density_per_m2: 0.025, radius_m: [0.3, 0.6], height_m: [8, 14]}
    - {kind: tree, density_per_m2: 0.012, radius_m: [0.03, 0.08], height_m: [2, 5]}
    - {kind: branch, density_per_m2: 0.06, radius_m: [0.02, 0.06], height_m: [0.5, 2.8], length_m: [1.0, 3.0]}
    - {kind: foliage, density_per_m2: 0.04, radius_m: [0.4, 1.0], height_m: [0.6, 2.6], length_m: [0.3, 0.8]}
    - {kind: bush, density_per_m2: 0.015, radius_m: [0.3, 0.8], height_m: [0.5, 1.4]}
    - {kind: rock, density_per_m2: 0.006, radius_m: [0.3, 0.8], height_m: [0.3, 0.8]}
appearance: {style: forest, ambient: 0.12, cloud_cover: 0.9, canopy_coverage: 0.95, haze_distance_m: 20}
