"""The Drake models: generated from the geometry file, up to date, loading offline, stable at the goal."""

import filecmp

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from pbd_drake.task import load_task
from pbd_drake.task.drake_models import AddSpindleTask, bundled_models_root, model_files, plant_config, write_models


def _build(task):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(plant_config(1e-3), builder)
    models = AddSpindleTask(plant, task)
    plant.Finalize()
    return builder.Build(), plant, models


def test_bundled_models_are_up_to_date(task, tmp_path):
    """Fails when models/ is stale: regenerate with `pbd-drake models`."""
    write_models(task.geometry, tmp_path)
    root = bundled_models_root()
    for rel in model_files(task.geometry):
        assert filecmp.cmp(tmp_path / rel, root / rel, shallow=False), f"models/{rel} is stale"
    bundled_meshes = {p.name for p in (root / "spindle_task").glob("*.obj")}
    assert bundled_meshes == {p.name for p in (tmp_path / "spindle_task").glob("*.obj")}


def test_plant_finalizes_with_expected_joints(task):
    _, plant, models = _build(task)
    assert plant.num_positions() == 4 and plant.num_velocities() == 4
    assert models.head_joint.position_upper_limits()[0] == pytest.approx(task.geometry.max_compression)
    assert models.head_joint.position_lower_limits()[0] == 0.0
    assert plant.GetBodyByName("left_support").is_floating_base_body() is False


def test_simulation_at_goal_stays_at_goal(task):
    diagram, plant, models = _build(task)
    sim = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    models.set_configuration(plant, context, task.x_goal)
    np.testing.assert_allclose(models.configuration(plant, context), task.x_goal, atol=1e-12)
    worst = 0.0
    for t in np.linspace(0.05, 0.5, 10):
        sim.AdvanceTo(t)
        x = models.configuration(plant, context)
        reading = task.oracle.read(x)
        assert reading.state == 1, f"left the goal at t = {t:.2f} s: {sorted(reading.contacts)}"
        # the deepest overlap of any vertex, including the contacts' own sub-tolerance squeeze
        worst = max(worst, max(-task.oracle.geometry.contact_tolerance, _deepest(task, x)))
    assert worst < 1e-3


def _deepest(task, x):
    from pbd_drake.task.contacts import phi, true_parameters

    g = task.geometry
    return max(-phi(true_parameters(g, task.oracle.by_label[c]), x)[0] for c in task.goal.contacts)


def test_other_geometry_generates_its_own_models(tmp_path):
    from pathlib import Path

    src = Path(bundled_models_root()) / "spindle_task.yaml"
    text = src.read_text().replace("stiffness: 200.0", "stiffness: 250.0")
    other = tmp_path / "stiffer.yaml"
    other.write_text(text)
    task = load_task(other)
    _, plant, models = _build(task)
    assert models.spring.stiffness() == pytest.approx(250.0)
