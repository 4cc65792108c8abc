"""Offline learning from demonstrations alone (thesis Chapters 3–5).

- :mod:`.identification`  constraint labels from PM triples: generation, numbering, merging (§3.4)
- :mod:`.datasets`        each constraint's samples from the recordings (§3.5.1)
- :mod:`.regression`      the four C-surface models, total least squares by SVD (§3.5)
- :mod:`.refinement`      beyond the thesis: correspondences settled from pose data
- :mod:`.cspace`          the learned partial C-space model (states, C-surfaces, projection)

Learning reads recordings only: ``t``, ``pose``, ``wrench`` and the PM triples, plus the
sensors' stated noise. It never reads the geometry file.
"""
