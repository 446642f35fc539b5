# A perimeter survey at the edge of GPS coverage, at survey scale: the paper's agent maps a field
# (air quality along a fence line, say) on a 150 m loop that runs 1.2 m outside a large GPS-covered
# site (a disk of radius 148.8 m, e.g. the reach of a local RTK base station). Each excursion can
# follow only a few metres of the loop before the estimate must be corrected, so the design has
# about a hundred cycles (issue 10's and 11's long certified loop). A 2 Hz sensor keeps the run's
# files small; the controller runs at 1 kHz (simulation.dt 1 ms): at 500 Hz the hold of the digital
# loop (designer/certificate.py) costs more than this design's certified margin.
name: perimeter_loop

field:
  sources:                 # [x m, y m, intensity]: four plumes along the fence
    - [-150.0, 0.0, 5.0]
    - [150.0, 0.0, 5.0]
    - [0.0, 150.0, 4.0]
    - [0.0, -150.0, 4.0]
  gamma: 0.02              # 1/m²: plumes about 7 m wide
  domain: [[-155.0, 155.0], [-155.0, 155.0]]
  units: "ppb"

gps:
  shape: disk
  center: [0.0, 0.0]
  radius: 148.8

path:
  shape: circle
  center: [0.0, 0.0]
  radius: 150.0

dynamics:
  A: 0.5

disturbance:
  kind: uniform
  low: 0.0
  high: 0.06

gains:
  k1: 3.0
  k2: 3.0

bounds:
  V_u: 0.2025
  V_l: 1.0e-4

initial:                   # the agent starts at the site's centre, 148.8 m from the fence
  x: [0.1, 0.2, 0.0]
  x_hat: [0.2, 0.3, 0.5235987755982988]

design:
  kind: optimised
  weights: [0.3, 0.4, 0.3] # the heuristic's split: the paper's 0.2/0.6/0.2 leaves U1 and U3 too short
  v_max: 10.0
  max_cycles: 300

sensor:
  sigma: 0.05
  rate: 2.0                # Hz

simulation:
  dt: 0.001                # s; the control rate defaults to 1/dt = 1 kHz
  seed: 0

map:
  band: 2.0                # m: judged within 2 m of the fence line
