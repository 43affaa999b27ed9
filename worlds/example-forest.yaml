# A mixed forest between park and dense, with a few explicit obstacles near the start.
# Schema: docs/worlds.md. Fly it: forestpilot sim render --world worlds/example-forest.yaml --out out
name: example-forest
base: park                 # start from the park preset, override below
flight: {speed_mps: 1.2, altitude_m: 1.5}
camera: {width: 320, height: 240, hfov_deg: 93, rate_hz: 15, noise_stddev: 3}
control: {rate_hz: 10}
vehicle: {latency_s: 0.1, body_radius_m: 0.25}
forest:
  tile_size_m: 20
  clear_radius_m: 3
  populations:
    - {kind: tree, density_per_m2: 0.03, radius_m: [0.10, 0.40], height_m: [10, 20]}
    - {kind: tree, density_per_m2: 0.01, radius_m: [0.03, 0.09], height_m: [4, 8]}
    - {kind: branch, density_per_m2: 0.01, radius_m: [0.02, 0.05], height_m: [0.8, 2.5], length_m: [1, 2.5]}
    - {kind: foliage, density_per_m2: 0.008, radius_m: [0.4, 0.9], height_m: [0.8, 2.5], length_m: [0.3, 0.7]}
    - {kind: bush, density_per_m2: 0.005, radius_m: [0.4, 0.9], height_m: [0.6, 1.4]}
    - {kind: rock, density_per_m2: 0.002, radius_m: [0.2, 0.6], height_m: [0.2, 0.6]}
appearance: {style: forest, haze_distance_m: 45, canopy_coverage: 0.5}
obstacles:
  - {kind: tree, x_m: 6, y_m: 0.4, radius_m: 0.3, height_m: 14, crown_radius_m: 2.5, crown_base_m: 7}
  - {kind: pole, x_m: 9, y_m: -1, radius_m: 0.06, height_m: 4}
  - {kind: sign, x_m: 11, y_m: 1.5, width_m: 0.9, top_m: 2.2, board_height_m: 0.6, yaw_deg: 90}
