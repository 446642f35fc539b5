# The paper's mission (problems/paper.yaml) flown by a vehicle whose velocity lags: a first-order
# velocity loop of time constant 0.05 s whose acceleration saturates at 150 m/s² (README, "The
# vehicle"). The reference's acceleration is bounded (design.a_max) so that the lag's feed-forward
# stays small, and the agent may leave X_a at any level below V_u (the lag's share of V̄ is above V_l).
name: paper_lagged

field:
  sources:                 # [x m, y m, intensity]
    - [-2.0, 0.0, 5.0]
    - [2.0, 0.0, 5.0]
    - [0.0, 2.0, 4.0]
    - [0.0, -2.0, 4.0]
  gamma: 0.5               # 1/m²
  domain: [[-5.0, 5.0], [-5.0, 5.0]]

gps:
  shape: disk
  center: [0.0, 0.0]
  radius: 1.0

path:
  shape: circle
  center: [0.0, 0.0]
  radius: 2.0

dynamics:
  A: 0.5                   # f(x) = A x with A = 0.5 I3; L_f = ‖A‖₂ is derived

disturbance:
  kind: uniform            # each component of g uniform in [low, high]; ḡ = 0.06·√3 is derived
  low: 0.0
  high: 0.06

gains:
  k1: 3.0                  # observer gain, 3 I3
  k2: 3.0                  # tracking gain, 3 I3

bounds:
  V_u: 0.2025
  V_l: 1.0e-4

initial:
  x: [0.1, 0.2, 0.0]                      # true state [px m, py m, θ rad]
  x_hat: [0.2, 0.3, 0.5235987755982988]   # estimate; θ̂ = π/6

dwell:
  bound: sharp             # the comparison-lemma bound on ‖e1‖ (DESIGN.md §2b): Δt_u = 2.6716 s; `paper` for eq. (24), 2.1472 s

design:
  kind: optimised         # the NLP (certified by default); `--design heuristic` for the paper's fixed weights
  weights: [0.2, 0.6, 0.2]  # the heuristic's split of the dwell outside GPS between U1, U2, U3
  v_max: 10.0              # m/s on every segment
  a_max: 20.0              # m/s², the reference's peak acceleration
  exit_level: free
  # cushion_depth: 0.9     # m; default 2√V_u

vehicle:
  velocity_lag: 0.05       # s, τ of the velocity loop
  a_max: 150.0             # m/s², its saturation (the certificate needs W/τ below it)

sensor:
  sigma: 0.05
  rate: 20.0               # Hz

simulation:
  dt: 0.001                # s
  seed: 0
  settle: 0.5              # s simulated after the last return to X_a

map:
  restarts: 3
  mean: zero
  grid: 50
  band: 0.5                # m, half-width of the band around the path
