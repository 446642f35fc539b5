# A smaller field of the kind of issue 24 (tests/missions/mower_30x15.yaml): 20 m × 10 m swept in
# 2.5 m strips (4 lines, 87.5 m of path) beside the same 3 m × 3 m pad, v_max 4 m/s. Its searched
# optimum used to be 5 cycles (68.41 s) whose first cycle is a degenerate hop (a U2 arc of 3e-11 m).
name: mower_20x10

field:
  sources:                 # [x m, y m, intensity]
    - [6.7, 3.3, 3.0]
    - [13.3, 6.7, 2.0]
  gamma: 0.05              # 1/m²
  domain: [[-5.0, 21.0], [-1.0, 11.0]]

gps:
  shape: box               # the pad, beside the field's west side
  lower: [-4.0, 0.0]
  upper: [-1.0, 3.0]

path:
  shape: lawnmower
  over: {shape: rectangle, lower: [0.0, 0.0], upper: [20.0, 10.0]}
  spacing: 2.5             # m between sweep lines
  direction: x

dynamics:
  A: 0.0

disturbance:
  kind: uniform
  low: -0.013
  high: 0.013

gains:
  k1: 3.0
  k2: 3.0

bounds:
  V_u: 0.09                # cushion 2√V_u = 0.6 m fits in the pad (inradius 1.5 m)
  V_l: 1.0e-5

initial:
  x: [-2.5, 1.55]
  x_hat: [-2.5, 1.5]

design:
  kind: optimised
  v_max: 4.0               # m/s

sensor:
  sigma: 0.05
  rate: 2.0

simulation:
  dt: 0.005
  seed: 0
  settle: 0.5

map:
  restarts: 1
