"""Named views of the vectors the systems pass: the spindle's configuration and the setpoint.

``Configuration(x)`` views a ``(4,)`` ``[y, z, θ, δ]`` [m, m, rad, m] (the planar pose of the
body and the head's spring travel) as ``x.y``, ``x.z``, ``x.theta``, ``x.delta``; ``Setpoint(u)``
a ``(6,)`` ``[y, z, θ, Fy, Fz, T]`` [m, m, rad, N, N, N m] (the discrete event controller's
position and force command) with :data:`POSE` and :data:`FORCE` its two halves. Both are
``pydrake.common.containers.namedview``: views, not copies, of the array given.
"""

from pydrake.common.containers import namedview

Configuration = namedview("Configuration", ["y", "z", "theta", "delta"])
Setpoint = namedview("Setpoint", ["y", "z", "theta", "Fy", "Fz", "T"])

#: The setpoint's planar pose ``[y, z, θ]`` and its force ``[Fy, Fz, T]``.
POSE, FORCE = slice(0, 3), slice(3, 6)
