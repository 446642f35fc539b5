# An infeasible mission, kept as an example of the error it gives: the pipeline inspection of
# pipeline_inspection.yaml with a slow crawler (0.2 m/s). The path comes 0.5 m from the stations,
# but going out to it, along a 1/100 of it and back to a cushion 0.6 m deep, all within one dwell
# outside GPS (13.55 s under the sharp bound), needs at least 0.236 m/s even with 100 cycles:
# `designer run` exits with code 2 and the message "v_max 0.2 m/s cannot carry the agent out to the path and back within
# the dwell bound ...".
name: too_slow

field:
  sources:
    - [3.0, 0.5, 3.0]
    - [7.5, -0.5, 2.0]
  gamma: 1.0
  domain: [[-3.0, 13.0], [-3.0, 3.0]]

gps:
  shape: union
  regions:
    - {shape: disk, center: [-1.5, 0.0], radius: 1.0}
    - {shape: disk, center: [11.5, 0.0], radius: 1.0}

path:
  shape: polyline
  points: [[0.0, 0.0], [4.0, 0.8], [7.0, -0.8], [10.0, 0.0]]

dynamics:
  A: 0.1

disturbance:
  kind: uniform
  low: -0.01
  high: 0.01

gains:
  k1: 3.0
  k2: 3.0

bounds:
  V_u: 0.09
  V_l: 1.0e-5

initial:
  x: [-1.5, 0.1]
  x_hat: [-1.45, 0.05]

design:
  kind: optimised
  v_max: 0.2               # m/s: too slow

sensor:
  sigma: 0.05
  rate: 5.0

simulation:
  dt: 0.002

map:
  restarts: 1
