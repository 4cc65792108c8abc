"""The task geometry file: schema, validation, labelled polygons and their placement.

Frames and coordinates (thesis Fig. 2.1(b)); SI units throughout (m, rad, N).

- Task frame ``T``, in the horizontal plane of the base-board: ``y`` points away from the
  demonstrator (into the supports), ``z`` points from the right support to the left one,
  and ``x = y × z`` points up. In Drake's world frame ``W`` (z up) this is
  ``X_W = y``, ``Y_W = z``, ``Z_W = up``; a rotation ``θ`` is about the vertical.
- Body frame ``B`` of the spindle body: its ``z_B`` axis is the spindle axis, pointing
  toward the head; the configuration ``x = [y, z, θ, δ]`` places ``B`` at ``p = (y, z)``,
  rotated by ``θ``: a body point ``q_B`` sits at ``p + R(θ) q_B``.
- Head frame ``H``: ``B`` translated by ``-δ`` along ``z_B``. ``δ ∈ [0, δmax]`` is the
  compression of the spring-loaded head; at ``δ = 0`` the head is fully out.

Every polygon is listed counter-clockwise in ``(y, z)`` (with ``y`` as abscissa), each in
its own frame: head in ``H``, body in ``B``, supports in ``T``. Vertices are lettered
``a, b, c, …`` and edges numbered ``1, 2, …`` across the four bodies in the order head,
body, left support, right support; edge ``k`` of a body runs from its ``k``-th listed
vertex to the next. A contact is named ``vertex-edge`` (``a-11``), as in the thesis.
"""

from __future__ import annotations

import difflib
import hashlib
import re
import string
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..inputs import finite_float, read_bytes, read_text
from . import polygon as pg
from .strict_yaml import short_text, load_yaml

SCHEMA_VERSION = 1

#: Largest geometry file read [bytes] (the bundled one is under 4 KB).
MAX_GEOMETRY_BYTES = 256 * 1024
#: Most vertices of one polygon.
MAX_VERTICES = 10_000
#: Largest ``|coordinate|`` of a polygon vertex [m].
MAX_COORDINATE = 10.0
#: Upper bounds of the numeric fields, generous for any table-top task (SI units).
FIELD_BOUNDS = {
    "spindle.spring.stiffness": 1e9, "spindle.spring.preload": 1e6, "spindle.spring.max_compression": 1.0,
    "metric.characteristic_length": 10.0, "oracle.contact_tolerance": 1.0,
    "drake.body_mass": 1e4, "drake.head_mass": 1e4, "drake.spindle_height": 10.0, "drake.support_height": 10.0,
    "drake.friction": 10.0, "drake.point_contact_stiffness": 1e12, "drake.hunt_crossley_dissipation": 1e6,
    "drake.head_damping": 1e9,
}
#: ``|y|, |z|, |θ|, |δ|`` of ``goal.initial_guess`` [m, m, rad, m].
GUESS_BOUNDS = (10.0, 10.0, 50.0, 1.0)

#: Body names in labelling order.
BODY_NAMES = ("head", "body", "left_support", "right_support")
MOVING_BODIES = ("head", "body")
SUPPORTS = ("left_support", "right_support")


def vertex_letters(count: int) -> list[str]:
    """``a … z, aa, ab, …``: the first ``count`` vertex labels."""
    letters = string.ascii_lowercase
    out = []
    for i in range(count):
        label, n = "", i
        while True:
            label = letters[n % 26] + label
            n = n // 26 - 1
            if n < 0:
                break
        out.append(label)
    return out


def rotation(theta: float) -> np.ndarray:
    """``R(θ)``, shape ``(2, 2)``: rotates ``(y, z)`` components by ``θ`` [rad] about the vertical."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class LabelledPolygon:
    """One body's outline in its own frame.

    Attributes
    ----------
    name : str
        ``"head"``, ``"body"``, ``"left_support"`` or ``"right_support"``.
    vertices : ndarray, shape (k, 2), [m]
        Counter-clockwise ``(y, z)`` vertices in the body's frame.
    vertex_labels : tuple of str, length k
    edge_labels : tuple of int, length k
        Edge ``i`` joins ``vertices[i]`` to ``vertices[(i + 1) % k]``.
    """

    name: str
    vertices: np.ndarray
    vertex_labels: tuple[str, ...]
    edge_labels: tuple[int, ...]

    @property
    def outward_normals(self) -> np.ndarray:
        """Unit outward edge normals in the body's frame, shape ``(k, 2)``."""
        return pg.outward_normals(self.vertices)


@dataclass(frozen=True)
class Spring:
    """The head spring. ``force(δ) = preload + stiffness · δ`` pushes the head out."""

    stiffness: float  # N/m
    preload: float  # N at δ = 0
    max_compression: float  # m, δmax


@dataclass(frozen=True)
class DrakeProperties:
    """What only the Drake models need: masses, heights, contact and friction."""

    body_mass: float  # kg
    head_mass: float  # kg
    spindle_height: float  # m, thickness of the spindle (box model) in the vertical
    support_height: float  # m
    friction: float  # Coulomb coefficient, spindle on supports
    point_contact_stiffness: float  # N/m
    hunt_crossley_dissipation: float  # s/m
    head_damping: float  # N s/m, viscous friction of the head sliding in the body


@dataclass(frozen=True)
class TaskGeometry:
    """The spindle-assembly task as read from its geometry file.

    Attributes
    ----------
    source : Path
        The file it was read from.
    sha256 : str
        Hash of the file's bytes (recordings carry it to name their geometry).
    name : str
    polygons : dict of str → LabelledPolygon
        ``head`` (frame H), ``body`` (frame B), ``left_support``, ``right_support`` (frame T).
    spring : Spring
    drake : DrakeProperties
    goal_contacts : tuple of str
        The contact labels that define the goal formation.
    characteristic_length : float, [m]
        ``ρ`` of the C-space metric: ``θ`` is weighted by ``ρ`` (see :mod:`.metric`).
    contact_tolerance : float, [m]
        Gap (or overlap) up to which the oracle counts a vertex–edge pair as in contact.
    goal_guess : ndarray, shape (4,), or None
        Optional starting point for solving the goal configuration.
    """

    source: Path
    sha256: str
    name: str
    polygons: dict[str, LabelledPolygon]
    spring: Spring
    drake: DrakeProperties
    goal_contacts: tuple[str, ...]
    characteristic_length: float
    contact_tolerance: float
    goal_guess: np.ndarray | None = None
    _vertex_index: dict[str, tuple[str, int]] = field(default_factory=dict, repr=False, compare=False)
    _edge_index: dict[int, tuple[str, int]] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        for name, poly in self.polygons.items():
            for i, label in enumerate(poly.vertex_labels):
                self._vertex_index[label] = (name, i)
            for i, label in enumerate(poly.edge_labels):
                self._edge_index[label] = (name, i)

    # ----- labels -------------------------------------------------------------------
    def vertex_owner(self, label: str) -> tuple[str, int]:
        """``(body name, index)`` of vertex ``label``; ``KeyError`` if unknown."""
        return self._vertex_index[label]

    def edge_owner(self, label: int) -> tuple[str, int]:
        """``(body name, index)`` of edge ``label``; ``KeyError`` if unknown."""
        return self._edge_index[label]

    @property
    def vertex_labels(self) -> list[str]:
        return [v for name in BODY_NAMES for v in self.polygons[name].vertex_labels]

    @property
    def edge_labels(self) -> list[int]:
        return [e for name in BODY_NAMES for e in self.polygons[name].edge_labels]

    # ----- placement ----------------------------------------------------------------
    @property
    def max_compression(self) -> float:
        return self.spring.max_compression

    def frame_pose(self, name: str, x) -> tuple[np.ndarray, np.ndarray]:
        """``(R, p)`` placing body ``name``'s frame in T at configuration ``x``.

        A point ``q`` of that body's polygon sits at ``R @ q + p`` in the task frame.
        """
        y, z, theta, delta = np.asarray(x, dtype=float)
        if name in SUPPORTS:
            return np.eye(2), np.zeros(2)
        R = rotation(theta)
        p = np.array([y, z])
        if name == "head":
            p = p + R @ np.array([0.0, -delta])
        return R, p

    def placed(self, name: str, x) -> np.ndarray:
        """World ``(y, z)`` vertices of body ``name`` at configuration ``x``, shape ``(k, 2)``."""
        R, p = self.frame_pose(name, x)
        return self.polygons[name].vertices @ R.T + p

    def placed_all(self, x) -> dict[str, np.ndarray]:
        """:meth:`placed` for every body."""
        return {name: self.placed(name, x) for name in BODY_NAMES}

    def uncompressed_length(self) -> float:
        """Spindle length at ``δ = 0`` along its axis, tip of the head to the far body end [m]."""
        head_z = self.polygons["head"].vertices[:, 1]
        body_z = self.polygons["body"].vertices[:, 1]
        return float(max(head_z.max(), body_z.max()) - min(head_z.min(), body_z.min()))

    def support_gap(self) -> float:
        """Distance between the supports' innermost points along ``z`` [m]."""
        return float(self.polygons["left_support"].vertices[:, 1].min()
                     - self.polygons["right_support"].vertices[:, 1].max())


# ---------------------------------------------------------------------------------------
# Reading and validating the file
# ---------------------------------------------------------------------------------------

class _Reader:
    """Walks the parsed YAML, raising :class:`InputError` that names file and field."""

    def __init__(self, source: Path):
        self.source = source

    def fail(self, field_path: str, message: str):
        raise InputError(message, source=self.source, field=field_path)

    def mapping(self, data, field_path: str, keys: tuple[str, ...], optional: tuple[str, ...] = ()):
        if not isinstance(data, dict):
            self.fail(field_path or "(top level)", f"expected a mapping, got {type(data).__name__}")
        unknown = sorted(short_text(str(k)) for k in set(data) - set(keys) - set(optional))
        if unknown:
            close = difflib.get_close_matches(unknown[0], keys + optional, n=1)
            hint = f"did you mean {close[0]!r}?" if close else f"expected one of: {', '.join(keys + optional)}"
            self.fail(_join(field_path, unknown[0]), f"unknown field ({hint})")
        for key in keys:
            if key not in data:
                self.fail(_join(field_path, key), "missing required field")
        return data

    def number(self, data, field_path: str, *, positive: bool = False, nonnegative: bool = False,
               bound: float | None = None) -> float:
        """A finite number, ``|value| ≤ bound`` (default: :data:`FIELD_BOUNDS` of the field)."""
        if isinstance(data, str) and _YAML11_FLOAT.fullmatch(data.strip()):
            data = float(data)  # YAML 1.1 reads 2.0e5 (no exponent sign) as a string
        if isinstance(data, bool) or not isinstance(data, (int, float)):
            self.fail(field_path, f"expected a number, got {type(data).__name__} {short_text(repr(data))}")
        bound = FIELD_BOUNDS.get(field_path) if bound is None else bound
        value = finite_float(data, source=self.source, field=field_path,
                             lo=None if bound is None else -bound, hi=bound)
        if positive and value <= 0:
            self.fail(field_path, f"must be positive, got {value}")
        if nonnegative and value < 0:
            self.fail(field_path, f"must not be negative, got {value}")
        return value

    def string(self, data, field_path: str) -> str:
        if not isinstance(data, str):
            self.fail(field_path, f"expected a string, got {type(data).__name__} {short_text(repr(data))}")
        return data

    def polygon(self, data, field_path: str) -> np.ndarray:
        if not isinstance(data, list):
            self.fail(field_path, f"expected a list of [y, z] points, got {type(data).__name__}")
        if len(data) > MAX_VERTICES:
            self.fail(field_path, f"{len(data)} vertices; at most {MAX_VERTICES}")
        points = []
        for i, item in enumerate(data):
            where = f"{field_path}[{i}]"
            if not isinstance(item, list) or len(item) != 2:
                self.fail(where, f"expected a [y, z] pair, got {short_text(repr(item))}")
            points.append([self.number(item[0], where + "[0]", bound=MAX_COORDINATE),
                           self.number(item[1], where + "[1]", bound=MAX_COORDINATE)])
        poly = np.array(points, dtype=float).reshape(-1, 2)
        problem = pg.simplicity_problem(poly)
        if problem:
            self.fail(field_path, f"not a simple polygon: {problem}")
        if pg.signed_area(poly) < 0:
            self.fail(field_path, "vertices are listed clockwise; list them counter-clockwise in (y, z)")
        return poly


_YAML11_FLOAT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def read_geometry(path: str | Path) -> TaskGeometry:
    """Read and validate a task geometry file (the shapes; the goal is solved in :mod:`.load`).

    Raises
    ------
    InputError
        Naming the file and the field, for any missing, mistyped or inconsistent field.
    """
    path = Path(path)
    try:
        raw = read_bytes(path, max_bytes=MAX_GEOMETRY_BYTES)  # hashed as they are, below
        text = read_text(path, max_bytes=MAX_GEOMETRY_BYTES)
    except InputError as exc:
        raise InputError(exc.message.replace("cannot read", "cannot read the geometry file", 1),
                         source=path) from None
    data = load_yaml(path, text)
    if data is None:
        raise InputError("the file is empty (expected the task's geometry as a YAML mapping)", source=path)
    r = _Reader(path)
    top = r.mapping(data, "", ("schema_version", "name", "spindle", "supports", "goal", "metric", "oracle", "drake"))
    version = top["schema_version"]
    if not isinstance(version, int) or isinstance(version, bool):
        r.fail("schema_version", f"expected an integer, got {short_text(repr(version))}")
    if version > SCHEMA_VERSION:
        r.fail("schema_version",
               f"version {version} is newer than this pbd_drake reads ({SCHEMA_VERSION}); upgrade pbd_drake")
    if version < 1:
        r.fail("schema_version", f"unknown version {version}")
    name = r.string(top["name"], "name")

    spindle = r.mapping(top["spindle"], "spindle", ("body", "head", "spring"))
    body = r.mapping(spindle["body"], "spindle.body", ("vertices",))
    head = r.mapping(spindle["head"], "spindle.head", ("vertices",))
    spring_d = r.mapping(spindle["spring"], "spindle.spring", ("stiffness", "preload", "max_compression"))
    spring = Spring(
        stiffness=r.number(spring_d["stiffness"], "spindle.spring.stiffness", positive=True),
        preload=r.number(spring_d["preload"], "spindle.spring.preload", nonnegative=True),
        max_compression=r.number(spring_d["max_compression"], "spindle.spring.max_compression", positive=True),
    )
    supports = r.mapping(top["supports"], "supports", ("left", "right"))
    left = r.mapping(supports["left"], "supports.left", ("vertices",))
    right = r.mapping(supports["right"], "supports.right", ("vertices",))

    raw_polys = {
        "head": r.polygon(head["vertices"], "spindle.head.vertices"),
        "body": r.polygon(body["vertices"], "spindle.body.vertices"),
        "left_support": r.polygon(left["vertices"], "supports.left.vertices"),
        "right_support": r.polygon(right["vertices"], "supports.right.vertices"),
    }
    count = sum(len(p) for p in raw_polys.values())
    letters = iter(vertex_letters(count))
    next_edge = 1
    polygons = {}
    for body_name in BODY_NAMES:
        verts = raw_polys[body_name]
        labels = tuple(next(letters) for _ in verts)
        edges = tuple(range(next_edge, next_edge + len(verts)))
        next_edge += len(verts)
        polygons[body_name] = LabelledPolygon(body_name, verts, labels, edges)

    goal = r.mapping(top["goal"], "goal", ("contacts",), optional=("initial_guess",))
    if not isinstance(goal["contacts"], list) or not goal["contacts"]:
        r.fail("goal.contacts", "expected a non-empty list of contact labels such as 'a-11'")
    goal_contacts = tuple(r.string(c, f"goal.contacts[{i}]") for i, c in enumerate(goal["contacts"]))
    guess = None
    if "initial_guess" in goal:
        g = goal["initial_guess"]
        if not isinstance(g, list) or len(g) != 4:
            r.fail("goal.initial_guess", f"expected [y, z, theta, delta], got {short_text(repr(g))}")
        guess = np.array([r.number(v, f"goal.initial_guess[{i}]", bound=b)
                          for i, (v, b) in enumerate(zip(g, GUESS_BOUNDS, strict=True))])

    metric = r.mapping(top["metric"], "metric", ("characteristic_length",))
    oracle = r.mapping(top["oracle"], "oracle", ("contact_tolerance",))
    dk = r.mapping(top["drake"], "drake", ("body_mass", "head_mass", "spindle_height", "support_height",
                                           "friction", "point_contact_stiffness", "hunt_crossley_dissipation",
                                           "head_damping"))
    drake = DrakeProperties(
        body_mass=r.number(dk["body_mass"], "drake.body_mass", positive=True),
        head_mass=r.number(dk["head_mass"], "drake.head_mass", positive=True),
        spindle_height=r.number(dk["spindle_height"], "drake.spindle_height", positive=True),
        support_height=r.number(dk["support_height"], "drake.support_height", positive=True),
        friction=r.number(dk["friction"], "drake.friction", nonnegative=True),
        point_contact_stiffness=r.number(dk["point_contact_stiffness"], "drake.point_contact_stiffness", positive=True),
        hunt_crossley_dissipation=r.number(dk["hunt_crossley_dissipation"], "drake.hunt_crossley_dissipation",
                                           nonnegative=True),
        head_damping=r.number(dk["head_damping"], "drake.head_damping", nonnegative=True),
    )
    geometry = TaskGeometry(
        source=path,
        sha256=hashlib.sha256(raw).hexdigest(),
        name=name,
        polygons=polygons,
        spring=spring,
        drake=drake,
        goal_contacts=goal_contacts,
        characteristic_length=r.number(metric["characteristic_length"], "metric.characteristic_length", positive=True),
        contact_tolerance=r.number(oracle["contact_tolerance"], "oracle.contact_tolerance", positive=True),
        goal_guess=guess,
    )
    _check_layout(geometry, r)
    return geometry


def _check_layout(g: TaskGeometry, r: _Reader) -> None:
    """Relations between the bodies that the rest of the system relies on."""
    head, body = g.polygons["head"].vertices, g.polygons["body"].vertices
    left, right = g.polygons["left_support"].vertices, g.polygons["right_support"].vertices
    if not pg.points_inside(np.array([[0.0, 0.0]]), body)[0]:
        r.fail("spindle.body.vertices", "the body frame origin (0, 0) must lie inside the body")
    if head[:, 1].max() <= body[:, 1].max():
        r.fail("spindle.head.vertices", "the head's tip must stick out beyond the body's +z end")
    # The head slides in the body: its inner end must stay inside the body at full compression.
    inner_end = head[head[:, 1] <= head[:, 1].min() + 1e-12]
    for delta in (0.0, g.max_compression):
        shifted = inner_end - np.array([0.0, delta])
        if not pg.points_inside(shifted, body).all():
            r.fail("spindle.head.vertices",
                   f"the head's inner end must stay inside the body for δ in [0, {g.max_compression}] m "
                   f"(it leaves the body at δ = {delta} m)")
    if head[:, 1].max() - g.max_compression <= body[:, 1].max():
        r.fail("spindle.spring.max_compression",
               "at full compression the head's tip would be inside the body; reduce max_compression")
    if left[:, 1].min() <= right[:, 1].max():
        r.fail("supports", "the left support must lie entirely at larger z than the right support")
    if g.contact_tolerance > 0.05 * g.support_gap():
        r.fail("oracle.contact_tolerance", "tolerance is implausibly large for the task's size")
