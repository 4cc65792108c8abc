# The spindle-assembly task (J. R. Chen 2001, §2.2): one source for the Drake models,
# the contact-state oracle and the demonstrator. Learning never reads this file.
#
# Units: SI (m, rad, N, kg). Task frame T in the horizontal plane: y points away from the
# demonstrator (into the supports), z from the right support to the left one, x = y × z up.
# Polygons are counter-clockwise [y, z] lists, each in its own frame:
#   head in H (= the body frame B shifted by -δ along the spindle axis z_B),
#   body in B (z_B is the spindle axis, pointing to the head), supports in T.
# Vertices are lettered a, b, c, ... and edges numbered 1, 2, ... across the bodies in the
# order head, body, left support, right support; edge k of a body runs from its k-th
# listed vertex to the next. With the vertices below:
#   head  a b c d        edges 1 (tip) 2 (front side) 3 (inner end, hidden) 4 (back side)
#   body  e f g h        edges 5 (left end) 6 (front side) 7 (right end) 8 (back side)
#   left  i .. p         edges 9 (lip face) 10 (rebate front wall) 11 (rebate bottom)
#                        12 (rebate back wall) 13 (inner face behind) 14 15 16 (outside)
#   right q .. x         edges 17 18 19 (outside) 20 (inner face behind) 21 (rebate back
#                        wall) 22 (rebate bottom) 23 (rebate front wall) 24 (lip face)
# Gap between the inner faces 150 mm; uncompressed spindle 180 mm; rebates 26 mm wide
# behind a 15 mm lip, 12.5 mm (left) and 10 mm (right) deep. Rebate bottoms slope 3° (deeper
# at the front) and front walls lean 6° (left, opening) and 8° (right, closing) so that the
# goal is four single vertex-edge contacts, and the spring seats the spindle against the
# rebates' inside front edges.
schema_version: 1
name: spindle-assembly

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
      - [0.013686, 0.0875]
      - [0.041, 0.086069]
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
      - [0.041, -0.075]
      - [0.041, -0.083711]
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
