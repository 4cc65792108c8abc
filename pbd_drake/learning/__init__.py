"""Offline learning from demonstrations alone (thesis Chapters 3–5).

- :mod:`.identification`  constraint labels from PM triples: generation, numbering, merging (§3.4)
- :mod:`.datasets`        each constraint's samples from the recordings (§3.5.1)
- :mod:`.regression`      the four C-surface models, total least squares by SVD (§3.5)
- :mod:`.refinement`      beyond the thesis: correspondences settled from pose data
- :mod:`.cspace`          the learned partial C-space model (states, C-surfaces, projection)
- :mod:`.position_commands`, :mod:`.roadmap`, :mod:`.position_parameters`, :mod:`.force_commands`:
  the commands P(t), F(t) on the learned surfaces (Chapter 4)
- :mod:`.strategy` with :mod:`.cost_weights`, :mod:`.automaton`, :mod:`.selectable_paths`: ``A_D``,
  its costs and the least-cost event paths (Chapter 5)
- :mod:`.process_monitor` with :mod:`.monitor_config`, :mod:`.monitor_features`,
  :mod:`.monitor_scoring`: the learned process monitor (§5.4.2)
- :mod:`.skill`           the skill file that holds all of it

Learning reads recordings only: ``t``, ``pose``, ``wrench`` and the PM triples, plus the
sensors' stated noise. It never reads the geometry file.
"""
