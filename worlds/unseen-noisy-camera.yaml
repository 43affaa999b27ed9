# An unseen forest for policies trained in `dense` (docs/worlds.md, "Unseen forests"): dense's
# mix of trees, branches, leaves, bushes and rocks, laid out on 25 m tiles (so other trees than on
# any dense line), seen in the park colour style (grass floor, lighter greens and bark, another
# haze colour) through a poor camera: sensor noise of std 8 levels (dense 2.5) and every frame
# re-encoded as JPEG of quality 40 (dense: none), as over a video link. The camera's size, field
# of view, rate and views, the flight, control and vehicle are dense's (inherited from
# `base: dense`; a dense policy refuses another camera).
#   forestpilot evaluate --world worlds/unseen-noisy-camera.yaml --world-seed 1 --pilot expert \
#       --seeds 11-50 --distance 250 --threads 1
name: unseen-noisy-camera
base: dense
camera: {noise_stddev: 8, jpeg_quality: 40}
forest:
  tile_size_m: 25
  populations:            # dense's mix (1/9 trees per m^2)
    - {kind: tree, density_per_m2: 0.0611, radius_m: [0.10, 0.40], height_m: [10, 22]}
    - {kind: tree, density_per_m2: 0.05, radius_m: [0.025, 0.095], height_m: [3, 9]}
    - {kind: branch, density_per_m2: 0.0444, radius_m: [0.015, 0.05], height_m: [0.5, 2.8], length_m: [0.8, 2.5]}
    - {kind: foliage, density_per_m2: 0.0278, radius_m: [0.35, 0.9], height_m: [0.6, 2.6], length_m: [0.3, 0.7]}
    - {kind: bush, density_per_m2: 0.0111, radius_m: [0.3, 0.8], height_m: [0.5, 1.4]}
    - {kind: rock, density_per_m2: 0.0033, radius_m: [0.2, 0.6], height_m: [0.2, 0.6]}
appearance: {style: park, canopy_coverage: 0.7, haze_distance_m: 36, cloud_cover: 0.6}
