# A changed spindle-assembly task for benchmarks/generality.py: the bundled task
# (models/spindle_task.yaml, whose header explains every field) with the supports 10 mm
# further apart (each moved 5 mm outwards along z) and the spindle 10 mm longer (the body
# 5 mm longer at each end, the head moved with its end). Gap 160 mm, spindle 190 mm.
schema_version: 1
name: spindle-assembly-wide

spindle:
  head:
    vertices: [[0.009, 0.1175], [-0.009, 0.1175], [-0.009, 0.0575], [0.009, 0.0575]]
  body:
    vertices: [[0.011, 0.0725], [-0.011, 0.0725], [-0.011, -0.0725], [0.011, -0.0725]]
  spring:
    stiffness: 200.0        # N/m
    preload: 1.0            # N, at δ = 0 (the head rests on its stop)
    max_compression: 0.036  # m, δmax

supports:
  left:
    vertices:
      - [0.000000, 0.080000]
      - [0.015000, 0.080000]
      - [0.013686, 0.092500]
      - [0.041000, 0.091069]
      - [0.041000, 0.080000]
      - [0.080000, 0.080000]
      - [0.080000, 0.120000]
      - [0.000000, 0.120000]
  right:
    vertices:
      - [0.000000, -0.080000]
      - [0.000000, -0.120000]
      - [0.080000, -0.120000]
      - [0.080000, -0.080000]
      - [0.041000, -0.080000]
      - [0.041000, -0.088711]
      - [0.016405, -0.090000]
      - [0.015000, -0.080000]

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
