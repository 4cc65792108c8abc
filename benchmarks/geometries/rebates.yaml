# A changed spindle-assembly task for benchmarks/generality.py: the bundled task
# (models/spindle_task.yaml, whose header explains every field) with a shallower left
# rebate (10 mm deep, not 12.5; front wall and bottom at the same 6° and 3°) and a wider
# right rebate (30 mm, not 26; its back wall 4 mm further back, the bottom at the same 3°).
schema_version: 1
name: spindle-assembly-rebates

spindle:
  head:
    vertices: [[0.009, 0.1125], [-0.009, 0.1125], [-0.009, 0.0525], [0.009, 0.0525]]
  body:
    vertices: [[0.011, 0.0675], [-0.011, 0.0675], [-0.011, -0.0675], [0.011, -0.0675]]
  spring:
    stiffness: 200.0        # N/m
    preload: 1.0            # N, at δ = 0 (the head rests on its stop)
    max_compression: 0.036  # m, δmax

supports:
  left:
    vertices:
      - [0.000, 0.075]
      - [0.015, 0.075]
      - [0.013949, 0.085]
      - [0.041, 0.083582]
      - [0.041, 0.075]
      - [0.080, 0.075]
      - [0.080, 0.115]
      - [0.000, 0.115]
  right:
    vertices:
      - [0.000, -0.075]
      - [0.000, -0.115]
      - [0.080, -0.115]
      - [0.080, -0.075]
      - [0.045, -0.075]
      - [0.045, -0.083501]
      - [0.016405, -0.085]
      - [0.015, -0.075]

goal:
  # Head tip corner on the left rebate bottom, the left rebate's front edge on the head's
  # front side, the body's back corner on the right rebate bottom, its front corner on the
  # right rebate's front wall.
  contacts: [a-11, j-2, h-22, g-23]

metric:
  characteristic_length: 0.09   # m, ρ: θ counts as ρ·θ in C-space distances

oracle:
  contact_tolerance: 3.0e-4     # m, |φ| up to which a vertex touches an edge

drake:
  body_mass: 0.15               # kg, body with the craftwood block
  head_mass: 0.02               # kg
  spindle_height: 0.022         # m, thickness of the spindle's box model
  support_height: 0.05          # m
  friction: 0.3                 # Coulomb, spindle on supports
  point_contact_stiffness: 2.0e5  # N/m
  hunt_crossley_dissipation: 20.0 # s/m
  head_damping: 10.0            # N s/m, the head sliding in its bore
