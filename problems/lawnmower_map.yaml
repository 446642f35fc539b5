# problems/lawnmower_field.yaml designed for its map (design.objective: map, README "The map
# objective"): the same plot, pad, robot and wet patches, but the design is asked for the least
# predicted posterior std over the plot (field.domain is the plot's bounding box here) within a time
# budget of 12.65 s, 1.5 × the 8.433 s of lawnmower_field's time-optimal design. The search may change
# the strips' spacing and angle, slow the robot below v_max, and add returns to the pad; every
# candidate is the certified time-optimal design of its own strips and speed.
name: lawnmower_map

field:
  sources:                 # [x m, y m, intensity]
    - [1.5, 2.5, 3.0]
    - [3.0, 1.0, 2.0]
  gamma: 0.8               # 1/m²
  domain: [[0.3, 4.0], [0.3, 3.0]]  # the plot's bounding box: where the map is judged

gps:
  shape: box               # the landing pad
  lower: [-2.6, -2.6]
  upper: [-0.2, -0.2]

path:
  shape: lawnmower
  over:                    # the plot, an irregular quadrilateral
    shape: polygon
    vertices: [[0.3, 0.3], [3.5, 0.3], [4.0, 2.6], [0.6, 3.0]]
  spacing: 0.8             # m between sweep lines
  angle: 0.0               # degrees: lines along x

dynamics:
  A: 0.1                   # weak drift f(x) = 0.1 x; state [px, py]

disturbance:
  kind: uniform
  low: -0.01
  high: 0.01

gains:
  k1: 3.0
  k2: 3.0

bounds:
  V_u: 0.09                # cushion 2√V_u = 0.6 m fits in the pad (inradius 1.2 m)
  V_l: 1.0e-5

initial:
  x: [-1.4, -1.4]
  x_hat: [-1.35, -1.45]

design:
  kind: optimised
  v_max: 5.0               # m/s
  weights: [0.12, 0.57, 0.31]  # the heuristic's U1/U2/U3 split: the paper's 0.2/0.6/0.2 cannot fly this at v_max; these can (the fastest on a 0.01 grid)
  objective: map
  map_objective:
    measure: mean          # of the predicted posterior std over field.domain's grid
    time_budget: 12.65     # s: 1.5 × lawnmower_field's time-optimal 8.433 s

sensor:
  sigma: 0.05
  rate: 5.0

simulation:
  dt: 0.002
  seed: 0
  settle: 0.5

map:
  restarts: 1
  grid: 40
  band: 0.5
  prior:                   # what the designs' maps are predicted with before flight
    length_scale: 0.8      # m: the wet patches' width, 1/√(2·gamma)
    signal_variance: 2.0   # field units²
    noise_variance: 0.0025 # field units²: sensor.sigma²
