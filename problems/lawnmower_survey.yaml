# A lawn-mower survey of a 20 m × 10 m field, the kind of long mission the optimiser is built for:
# the robot sweeps the field in 2 m strips (about 130 m of path) and its only GPS fix is a 6 m × 6 m
# pad (a box) beside the field's west side, so it must come back to the pad again and again. The
# drift is zero (A = 0) and the disturbance small (±0.01 per component): the sharp dwell bound
# (DESIGN.md §2b) allows long stays outside, where the paper's eq. (24) allows only a few seconds.
name: lawnmower_survey

field:
  sources:                 # [x m, y m, intensity]: two wet patches
    - [6.0, 3.0, 3.0]
    - [14.0, 7.0, 2.0]
  gamma: 0.1               # 1/m²: patches a few metres wide
  domain: [[-8.0, 21.0], [-1.0, 11.0]]

gps:
  shape: box               # the pad; its inradius 3 m fits the cushion depth 2√V_u = 2.83 m
  lower: [-7.0, 2.0]
  upper: [-1.0, 8.0]

path:
  shape: lawnmower
  over: {shape: rectangle, lower: [0.0, 0.0], upper: [20.0, 10.0]}   # the field
  spacing: 2.0             # m between sweep lines
  direction: x             # lines along x

dynamics:
  A: 0.0                   # no drift; state [px, py]

disturbance:
  kind: uniform
  low: -0.01
  high: 0.01

gains:
  k1: 3.0
  k2: 3.0

bounds:
  V_u: 2.0
  V_l: 1.0e-4

initial:
  x: [-4.0, 5.05]
  x_hat: [-4.0, 5.0]

design:
  kind: optimised
  v_max: 3.0               # m/s: feasible under the sharp bound (infeasible under the paper's)

sensor:
  sigma: 0.05
  rate: 2.0

simulation:
  dt: 0.005
  seed: 0
  settle: 0.5

map:
  restarts: 1
  grid: 50
  band: 1.0
