"""The spindle-assembly task (thesis §2.2–2.4, §3.3, §3.5.1).

- :mod:`.polygon`   plain 2-D polygon geometry (no task knowledge);
- :mod:`.geometry`  the task geometry file: schema, validation, labelled polygons,
  placement as a function of the configuration ``x = [y, z, θ, δ]``;
- :mod:`.contact_type` the constraint types (``hev``, ``hve``, ``bev``, ``bve`` and the
  off-nominal four), one enum;
- :mod:`.contacts`  vertex–edge contacts, their thesis types and true C-surface
  parameters (eqs. 3.3–3.8);
- :mod:`.oracle`    ground-truth contact states, penetration, state ids, PM triples;
- :mod:`.goal`      the goal formation solved from its named contacts;
- :mod:`.metric`    the C-space distance and path length;
- :mod:`.load`      :func:`load_task`, the one entry point that does all of the above;
- :mod:`.plot`      the labelled top view;
- :mod:`.drake_models` SDFormat generation and ``AddSpindleTask`` for a MultibodyPlant.

Importing a submodule (``contact_type``, ``polygon``) does not load the rest: :func:`load_task`
and :func:`default_geometry_path` are read from :mod:`.load` when first asked for.
"""

__all__ = ["load_task", "default_geometry_path"]


def __getattr__(name: str):
    if name in __all__:
        from . import load

        return getattr(load, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
