"""The spindle-assembly task (thesis §2.2–2.4, §3.3, §3.5.1).

- :mod:`.polygon`   plain 2-D polygon geometry (no task knowledge);
- :mod:`.geometry`  the task geometry file: schema, validation, labelled polygons,
  placement as a function of the configuration ``x = [y, z, θ, δ]``;
- :mod:`.contacts`  vertex–edge contacts, their thesis types and true C-surface
  parameters (eqs. 3.3–3.8);
- :mod:`.oracle`    ground-truth contact states, penetration, state ids, PM triples;
- :mod:`.goal`      the goal formation solved from its named contacts;
- :mod:`.metric`    the C-space distance and path length;
- :mod:`.load`      :func:`load_task`, the one entry point that does all of the above;
- :mod:`.plot`      the labelled top view;
- :mod:`.drake_models` SDFormat generation and ``AddSpindleTask`` for a MultibodyPlant.
"""

from .load import load_task, default_geometry_path  # noqa: F401
