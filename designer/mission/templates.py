"""`designer init`: commented mission files that run as they are, one per kind of mission.

Every key carries its unit and meaning; the optional keys are commented out with their defaults,
so a new user can read what each does and change it in place. The numbers are those of the
missions of problems/ (each feasible for both designs at its ``v_max``).
"""

from __future__ import annotations

import os
from pathlib import Path

from designer.mission.errors import MissionError

#: The templates, each its mission-specific sections: what it models, the field, the GPS region,
#: the path, the initial state and the speed (the sections every mission shares follow them).
TEMPLATES = {
    "paper": {
        "about": "the paper's mission: a GPS disk of radius 1 m and a circular survey path of radius 2 m around it",
        "field": """field:
  sources:                  # Gaussian sources, each [x m, y m, intensity in field units]
    - [-2.0, 0.0, 5.0]
    - [2.0, 0.0, 5.0]
    - [0.0, 2.0, 4.0]
    - [0.0, -2.0, 4.0]
  gamma: 0.5                # 1/m², decay of every source
  # domain: [[-5.0, 5.0], [-5.0, 5.0]]   # m, [min, max] per axis where the map is judged
  # units: ""               # the field's unit for the figures, e.g. "µg/m³"
""",
        "gps": """gps:                        # X_a, the GPS region (the first 2 state components are the position)
  shape: disk               # disk, box, polygon, halfspace or union
  center: [0.0, 0.0]        # m
  radius: 1.0               # m
""",
        "path": """path:                       # the survey path, in X_u (outside the GPS region)
  shape: circle             # circle, polyline, spline or lawnmower
  center: [0.0, 0.0]        # m
  radius: 2.0               # m
""",
        "state": ("[0.1, 0.2, 0.0]", "[0.2, 0.3, 0.5235987755982988]", "[px m, py m, θ rad]", "0.5", "0.0", "0.06", "0.2025", "1.0e-4"),
        "v_max": "10.0", "weights": None,
    },
    "lawnmower": {
        "about": "a lawn-mower survey of a four-sided field, GPS on a box-shaped pad at one corner",
        "field": """field:
  sources:                  # Gaussian sources, each [x m, y m, intensity in field units]
    - [1.5, 2.5, 3.0]
    - [3.0, 1.0, 2.0]
  gamma: 0.8                # 1/m², decay of every source
  domain: [[-3.0, 6.0], [-3.0, 5.0]]   # m, [min, max] per axis where the map is judged (default ±5 m)
  # units: ""               # the field's unit for the figures, e.g. "µg/m³"
""",
        "gps": """gps:                        # X_a, the GPS region: the landing pad
  shape: box                # disk, box, polygon, halfspace or union
  lower: [-2.6, -2.6]       # m, the lower corner
  upper: [-0.2, -0.2]       # m, the upper corner
""",
        "path": """path:                       # the survey path, in X_u (outside the GPS region)
  shape: lawnmower          # circle, polyline, spline or lawnmower
  over:                     # the field swept
    shape: polygon          # rectangle or polygon: the area swept
    vertices: [[0.3, 0.3], [3.5, 0.3], [4.0, 2.6], [0.6, 3.0]]   # m
  spacing: 0.8              # m between the sweep lines
  # angle: 0.0              # degrees counter-clockwise from +x: the direction of the lines
""",
        "state": ("[-1.4, -1.4]", "[-1.35, -1.45]", "[px m, py m]", "0.1", "-0.01", "0.01", "0.09", "1.0e-5"),
        "v_max": "5.0", "weights": "[0.12, 0.57, 0.31]",
    },
    "pipeline": {
        "about": "a pipeline inspected along a polyline between two GPS clearings (a union of two disks)",
        "field": """field:
  sources:                  # leaks, each [x m, y m, intensity in field units]
    - [3.0, 0.5, 3.0]
    - [7.5, -0.5, 2.0]
  gamma: 1.0                # 1/m², decay of every source
  domain: [[-3.0, 13.0], [-3.0, 3.0]]  # m, [min, max] per axis where the map is judged (default ±5 m)
  # units: ""               # the field's unit for the figures, e.g. "µg/m³"
""",
        "gps": """gps:                        # X_a, the GPS region: two clearings
  shape: union              # disk, box, polygon, halfspace or union
  regions:
    - {shape: disk, center: [-1.5, 0.0], radius: 1.0}    # m
    - {shape: disk, center: [11.5, 0.0], radius: 1.0}    # m
""",
        "path": """path:                       # the survey path, in X_u (outside the GPS region)
  shape: polyline           # circle, polyline, spline or lawnmower
  points: [[0.0, 0.0], [4.0, 0.8], [7.0, -0.8], [10.0, 0.0]]   # m
  # closed: false           # true: back from the last point to the first
""",
        "state": ("[-1.5, 0.1]", "[-1.45, 0.05]", "[px m, py m]", "0.1", "-0.01", "0.01", "0.09", "1.0e-5"),
        "v_max": "5.0", "weights": "[0.05, 0.85, 0.10]",
    },
    "loop": {
        "about": "a closed sidewalk loop around a block, GPS only in the four street intersections (a union of boxes)",
        "field": """field:
  sources:                  # hot spots, each [x m, y m, intensity in field units]
    - [6.0, 2.0, 3.0]
    - [10.0, 8.0, 2.0]
  gamma: 0.5                # 1/m², decay of every source
  domain: [[-3.0, 15.0], [-3.0, 15.0]]  # m, [min, max] per axis where the map is judged (default ±5 m)
  # units: ""               # the field's unit for the figures, e.g. "µg/m³"
""",
        "gps": """gps:                        # X_a, the GPS region: the intersections, 3 m × 3 m
  shape: union              # disk, box, polygon, halfspace or union
  regions:
    - {shape: box, lower: [-1.5, -1.5], upper: [1.5, 1.5]}      # m
    - {shape: box, lower: [10.5, -1.5], upper: [13.5, 1.5]}
    - {shape: box, lower: [10.5, 10.5], upper: [13.5, 13.5]}
    - {shape: box, lower: [-1.5, 10.5], upper: [1.5, 13.5]}
""",
        "path": """path:                       # the survey path, in X_u (outside the GPS region)
  shape: polyline           # circle, polyline, spline or lawnmower
  points: [[2.5, 2.5], [9.5, 2.5], [9.5, 9.5], [2.5, 9.5]]   # m
  closed: true              # back from the last point to the first
""",
        "state": ("[0.0, 0.0, 0.0]", "[0.05, -0.05, 0.1]", "[px m, py m, θ rad]", "0.1", "-0.01", "0.01", "0.09", "1.0e-5"),
        "v_max": "4.0", "weights": "[0.13, 0.67, 0.20]",
    },
    "3d": {
        "about": "an underwater survey in 3-D, a lawn-mower sweep 2 m deep, GPS only near the surface (a half-space)",
        "field": """field:
  sources:                  # each [x m, y m, z m, intensity in field units]
    - [1.0, 1.0, -2.5, 3.0]
    - [4.0, 2.5, -1.5, 2.0]
  gamma: 0.6                # 1/m², decay of every source
  domain: [[-1.0, 6.0], [-1.0, 5.0], [-4.0, 0.5]]   # m, [min, max] per axis (default ±5 m)
  # units: ""               # the field's unit for the figures, e.g. "°C"
""",
        "gps": """gps:                        # X_a, the GPS region: z ≥ −0.3 m (the first 3 state components are the position)
  shape: halfspace          # disk, box, polygon, halfspace or union
  normal: [0.0, 0.0, 1.0]   # the region is normal · x ≥ offset
  offset: -0.3              # m
""",
        "path": """path:                       # the survey path, in X_u (outside the GPS region)
  shape: lawnmower          # circle, polyline, spline or lawnmower
  over: {shape: rectangle, lower: [0.0, 0.0], upper: [5.0, 4.0]}   # m, the area swept (x–y)
  spacing: 1.3              # m between the sweep lines
  # direction: x            # x or y: the direction of the lines
  z: -2.0                   # m, the depth of the sweep
""",
        "state": ("[0.0, 0.0, 0.2]", "[0.05, -0.05, 0.25]", "[px m, py m, pz m]", "0.1", "-0.01", "0.01", "0.09", "1.0e-5"),
        "v_max": "3.0", "weights": "[0.22, 0.49, 0.29]",
    },
}


def template_text(name: str) -> str:
    """The commented mission file of template ``name`` (one of :data:`TEMPLATES`)."""
    if name not in TEMPLATES:
        raise MissionError(f"--template must be one of {', '.join(TEMPLATES)}, got {name!r}")
    t = TEMPLATES[name]
    x, x_hat, components, A, low, high, V_u, V_l = t["state"]
    weights = (f"  weights: {t['weights']}     # the heuristic's split of the stay outside GPS between U1, U2, U3 "
               "(each in (0, 1), sum 1)\n" if t["weights"] else
               "  # weights: [0.2, 0.6, 0.2]  # the heuristic's split of the stay outside GPS between U1, U2, U3\n")
    return f"""# A mission for designer ({name} template, `designer init --template {name}`): {t['about']}.
# Run it as it is: `designer check FILE`, then `designer run FILE --out runs/NAME`. Units: metres,
# seconds; keys commented out are optional and show their defaults (README, "The mission file").
name: {name}_mission        # names the results folder

{t['field']}
{t['gps']}
{t['path']}
initial:
  x: {x}        # the true initial state {components}; its position in the GPS region
  x_hat: {x_hat}    # the initial estimate; the reference starts here

dynamics:
  A: {A}                    # 1/s, the drift f(x) = A x (a number is that times the identity)

disturbance:
  # kind: uniform           # each component of g uniform in [low, high], drawn every step
  low: {low}                # state units/s
  high: {high}                # state units/s
  # gbar: ...               # bound on ‖g‖; default derived, √n · max(|low|, |high|)

gains:
  k1: 3.0                   # 1/s, observer gain; λ_min(k1) must exceed ‖A‖₂
  k2: 3.0                   # 1/s, tracking gain, positive definite

bounds:
  V_u: {V_u}                # m², the ceiling of V = ½‖e1‖² + ½‖e2‖²: allows ‖x − x̂‖ ≤ √(2·V_u) m
  # max_position_error: ... # m, given instead of V_u: V_u = max_position_error²/2
  V_l: {V_l}                # m², the level V must fall to in the GPS region before leaving it

design:
  # kind: optimised         # optimised (the NLP) or heuristic (the paper's fixed weights)
  v_max: {t['v_max']}               # m/s, peak speed on every segment
{weights}  # cushion_depth: ...      # m, depth of each return inside the GPS region; default 2√V_u
  # a_max: ...              # m/s², peak acceleration (optimised design); default none
  # exit_level: fixed       # fixed, below_V_l or free: the level V̄ at which the agent leaves GPS
  # junctions: rest         # rest (stop between U1, U2, U3) or free (the optimiser picks the speeds there)
  # max_cycles: 100         # most cycles the optimiser tries

sensor:
  sigma: 0.05               # field units, standard deviation of the measurement noise
  rate: 5.0                 # Hz, samples per second while on the path

# simulation:               # every key has a default: the section is optional
#   dt: 0.001               # s, the plant's integration step
#   seed: 0                 # seed of the disturbance and the measurement noise
#   settle: 0.5             # s simulated after the last return into the GPS region
#   loop: digital           # digital (sampled at control_rate) or continuous

# map:                      # optional: the Gaussian-process map
#   restarts: 3             # extra random starts of the hyperparameter fit
#   grid: 50                # test points per axis over the domain
#   band: 0.5               # m, half-width of the band around the path where the map is judged

# dwell:                    # optional
#   bound: sharp            # sharp (comparison lemma) or paper (eq. 24): the growth of V̄ without GPS
"""


def write_template(name: str, out: str | os.PathLike) -> Path:
    """Write template ``name`` to the new file ``out``; never over an existing file or link.

    Raises
    ------
    MissionError
        For an unknown template, or when ``out`` exists or cannot be written.
    """
    text = template_text(name)
    out = Path(out)
    try:
        with open(out, "x", encoding="utf-8") as fh:  # "x": fails if anything is there, even a dangling link
            fh.write(text)
    except FileExistsError:
        raise MissionError(f"{out}: already exists; designer init never overwrites a file (choose another --out)") from None
    except OSError as exc:
        raise MissionError(f"{out}: cannot be written ({exc.strerror or exc.__class__.__name__})") from None
    return out
