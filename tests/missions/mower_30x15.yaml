# The field of issue 24: a 30 m × 15 m lawn-mower field swept in 3 m strips (5 lines, 162 m of
# path) beside a 3 m × 3 m GPS pad, v_max 4 m/s. Its searched optimum used to spend a cycle on a
# degenerate hop (a U2 arc of 5e-11 m), while its 5-cycle count came out short.
name: mower_30x15

field:
  sources:                 # [x m, y m, intensity]
    - [8.0, 5.0, 3.0]
    - [22.0, 10.0, 2.0]
  gamma: 0.05              # 1/m²
  domain: [[-5.0, 31.0], [-1.0, 16.0]]

gps:
  shape: box               # the pad, beside the field's west side
  lower: [-4.0, 0.0]
  upper: [-1.0, 3.0]

path:
  shape: lawnmower
  over: {shape: rectangle, lower: [0.0, 0.0], upper: [30.0, 15.0]}
  spacing: 3.0             # m between sweep lines
  direction: x

dynamics:
  A: 0.0

disturbance:
  kind: uniform
  low: -0.009
  high: 0.009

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
