# An arena-like slalom: four explicit scenarios, no procedural forest. Schema: docs/worlds.md.
# forestpilot sim render --world worlds/slalom.yaml --scenario 2 --seconds 30 --out out
name: slalom
base: arena
arena: true
scenarios:
  - name: empty
    start: [0, 0]
    goal: [8, 0]
  - name: one-pole
    start: [0, 0]
    goal: [8, 0]
    obstacles:
      - {kind: pole, x_m: 4, y_m: 0.1, radius_m: 0.08, height_m: 3}
  - name: gate
    start: [0, 0]
    goal: [8, 0]
    obstacles:
      - {kind: tree, x_m: 4, y_m: 0.7, radius_m: 0.12, height_m: 3, crown_radius_m: 0.6, crown_base_m: 2.1}
      - {kind: tree, x_m: 4, y_m: -0.7, radius_m: 0.12, height_m: 3, crown_radius_m: 0.6, crown_base_m: 2.1}
  - name: branch-and-bush
    start: [0, 0]
    goal: [8, 0]
    obstacles:
      - {kind: branch, from: [3, -1.2, 1.1], to: [3, 0.3, 1.3], radius_m: 0.03}
      - {kind: bush, x_m: 5.5, y_m: 0.3, radius_m: 0.6, half_height_m: 0.7}
