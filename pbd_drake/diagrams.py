"""Graphviz of the project's diagrams, written to ``diagrams/`` by ``pbd-drake diagrams``.

Drake numbers systems by a process-wide counter and lists connections in memory order, so
the raw graphviz of the same diagram differs from run to run; :func:`normalise_graphviz`
renumbers the ids by first appearance and sorts each block of connections, which makes the
committed ``.dot`` files comparable (a test fails when they are stale).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

from .errors import InputError
from .jsonfile import written_together

_ID = re.compile(r"(digraph _|cluster|\bs)(\d+)")
_EDGE = re.compile(r"^s\d+:y\d+:e -> s\d+:u\d+:w$")


def normalise_graphviz(text: str) -> str:
    """Renumber Drake's system ids by first appearance; sort each run of connection lines."""
    ids: dict[str, str] = {}

    def repl(m):
        return m.group(1) + ids.setdefault(m.group(2), str(len(ids)))

    lines = _ID.sub(repl, text).split("\n")
    out, run = [], []
    for line in lines + [""]:
        if _EDGE.match(line):
            run.append(line)
            continue
        out.extend(sorted(run))
        run = []
        out.append(line)
    return "\n".join(out[:-1])


def rig_graphviz(task) -> str:
    """Graphviz of the demonstration rig (a direct-head + direct-body demonstration)."""
    from .demonstration.person import DemonstratorConfig
    from .demonstration.rig import DemonstrationConfig, MakeDemonstrationDiagram

    config = DemonstrationConfig(DemonstratorConfig("direct-head", "direct-body"), seed=0)
    diagram = MakeDemonstrationDiagram(task, config).diagram
    return normalise_graphviz(diagram.GetGraphvizString(max_depth=1))


def live_rig_graphviz(task) -> str:
    """Graphviz of the live demonstration's rig: the rig with the teleoperator in the person's place.

    Drawing it needs a Meshcat (the teleoperator adds its buttons there), on localhost; the
    diagram is built in a child process, which takes the server with it (pydrake keeps a
    diagram with Python systems, and so its Meshcat, to the end of the process: see
    :mod:`.replay`).
    """
    from .replay import isolated

    return isolated(_live_rig_graphviz, task)


def _live_rig_graphviz(task) -> str:
    from .demonstration.live import LiveSession
    from .replay import Replay

    with Replay() as page:
        diagram = LiveSession(task, page.meshcat, seed=0, name="diagram").diagram
        return normalise_graphviz(diagram.GetGraphvizString(max_depth=1))


def structure_skill(task):
    """A skill learned from the bundled demonstrations without commands or cross-validation.

    The execution diagram's structure does not depend on what was learned; this keeps
    drawing it to a few seconds.
    """
    from .demonstration.recording import load_recordings
    from .learning import process_monitor as pm
    from .learning.command_set import synthesise
    from .learning.partial_cspace import learn_cspace
    from .learning.paths import demonstration_spans
    from .learning.pipeline import automaton_from
    from .learning.skill import Preset, Provenance, Skill
    from .learning.strategy import PRESETS, select_path

    recordings = load_recordings()
    cspace = learn_cspace(recordings, characteristic_length=task.geometry.characteristic_length)
    spans = demonstration_spans(recordings, cspace.thesis.numbered.states)
    automaton = automaton_from(cspace, spans)
    presets = {name: Preset(w, select_path(automaton, w)) for name, w in PRESETS.items()}
    return Skill(cspace.model, synthesise(cspace.model, spans, only=set()), automaton, presets,
                 pm.train(cspace.model, recordings[:1]), Provenance([], None))


def execution_graphviz(task) -> str:
    """Graphviz of the execution cell: the top level, with every HDS system's ports."""
    from .execution.diagram import MakeExecutionDiagram

    cell = MakeExecutionDiagram(task, structure_skill(task))
    return normalise_graphviz(cell.diagram.GetGraphvizString(max_depth=1))


def all_graphviz(task) -> dict[str, str]:
    """Every diagram's graphviz, by file stem."""
    return {"demonstration_rig": rig_graphviz(task), "live_demonstration_rig": live_rig_graphviz(task),
            "execution_cell": execution_graphviz(task)}


def write_diagrams(task, out: str | Path, svg: bool = True) -> list[Path]:
    """Write ``<name>.dot`` (and ``<name>.svg`` with graphviz's ``dot``) for every diagram.

    All or nothing: every file is rendered first, then all are renamed into place together.
    """
    out = Path(out)
    dot = shutil.which("dot")
    if svg and dot is None:
        raise InputError("graphviz's `dot` is not installed (apt-get install graphviz); "
                         "use --no-svg for the .dot files alone", field="--svg")
    files = {}
    for name, text in all_graphviz(task).items():
        data = text.encode("utf-8")
        files[out / f"{name}.dot"] = data
        if svg:
            files[out / f"{name}.svg"] = subprocess.run([dot, "-Tsvg"], input=data, capture_output=True,
                                                        check=True).stdout
    return written_together(files)
