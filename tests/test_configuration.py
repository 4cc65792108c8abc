"""The execution's configuration tree: YAML in and out, ``--config``/``--config-text`` on the command line,
the resolved tree recorded with every result, and each setting reaching the system it configures."""

import json
from dataclasses import replace

import pytest

from pbd_drake.cli import main
from pbd_drake.configuration import config_dict, dump_config, load_config
from pbd_drake.errors import InputError
from pbd_drake.evaluation.monte_carlo import trial_defaults
from pbd_drake.execution.config import ExecutionConfig
from pbd_drake.execution.perturbation import PerturbationModel
from pbd_drake.systems.controller_config import ControllerConfig


def run_cli(capsys, argv) -> tuple[int, str, str]:
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:
        rc = exc.code
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_a_config_goes_to_yaml_and_back_unchanged():
    config = replace(ExecutionConfig(), controller=replace(ControllerConfig(), speed=0.02), registration=None,
                     perturbation=PerturbationModel.scaled(2.0))
    back = load_config(ExecutionConfig(), text=dump_config(config))
    assert config_dict(back) == config_dict(config)          # (a loaded list is a list where a default is a tuple)
    assert back.controller == config.controller and back.perturbation.scale == 2.0
    assert config_dict(back)["registration"] is None and config_dict(back)["controller"]["speed"] == 0.02


def test_a_document_names_only_what_it_changes_and_the_text_comes_after_the_file(tmp_path):
    file = tmp_path / "cell.yaml"
    file.write_text("controller: {speed: 0.03, guard: 0.0}\narm: {backlash: [0, 0, 0, 0, 0]}\n")
    config = load_config(ExecutionConfig(), file=file, text="{controller: {speed: 0.02}}")
    assert config.controller.speed == 0.02 and config.controller.guard == 0.0          # text over file
    assert list(config.arm.backlash) == [0.0] * 5
    assert config.controller.timeout_s == ControllerConfig().timeout_s                  # the rest: defaults
    assert config_dict(config.rig) == config_dict(ExecutionConfig().rig)
    assert ExecutionConfig().controller.speed == 0.01                                   # defaults not touched


@pytest.mark.parametrize("text, words", [
    ("{controller: {sped: 0.02}}", ["--config-text", "sped"]),
    ("{controller: {speed: fast}}", ["--config-text", "fast"]),
    ("{controller: [1, 2}", ["--config-text", "ExecutionConfig"]),
])
def test_a_bad_document_is_named_with_what_is_wrong(text, words):
    with pytest.raises(InputError) as info:
        load_config(ExecutionConfig(), text=text)
    for w in words:
        assert w in str(info.value)


def test_the_cli_refuses_a_bad_setting_in_one_line(capsys, tmp_path):
    rc, _, err = run_cli(capsys, ["execute", "--config-text", "{monitor: psychic}"])
    assert rc == 2 and err.count("\n") == 1 and "--config-text: monitor: must be one of learned, oracle" in err
    rc, _, err = run_cli(capsys, ["evaluate", "--config", tmp_path / "missing.yaml"])
    assert rc == 2 and "missing.yaml: no such file" in err


def test_execute_takes_any_setting_from_the_config_and_records_the_resolved_tree(capsys, learned, tmp_path):
    file = tmp_path / "cell.yaml"
    file.write_text("max_duration_s: 9.0\ncontroller: {timeout_s: 5.0}\n")
    rc, out, err = run_cli(capsys, ["execute", "--skill", learned[0], "--preset", "time", "--config", file,
                                    "--config-text", "{controller: {timeout_s: 0.25}, registration: null}",
                                    "--max-duration", "2", "--json"])
    assert rc == 0, err
    doc = json.loads(out)
    config = doc["config"]
    assert config["controller"]["timeout_s"] == 0.25 and config["registration"] is None
    assert config["max_duration_s"] == 2.0 and config["preset"] == "time"           # the command's options last
    assert doc["stop_reason"] == "time-out: 0 s in state 2"                         # and the run obeyed it
    assert doc["support_displacement"] is None                                      # no registration in the cell
    assert load_config(ExecutionConfig(), text=json.dumps(config)) == load_config(
        ExecutionConfig(), text=json.dumps(config))                                   # the record loads back


def test_evaluate_writes_the_resolved_tree_with_its_trials(capsys, learned, tmp_path):
    out_file = tmp_path / "trials.json"
    rc, _, err = run_cli(capsys, ["evaluate", "--skill", learned[0], "--presets", "time", "--trials", "1",
                                  "--jobs", "1", "--max-duration", "0.3", "--lift-off", "1",
                                  "--config-text", "{controller: {speed: 0.02}, perturbation: {grasp_offset: 0.0}}",
                                  "--out", out_file, "--json"])
    assert rc == 0, err
    written = json.loads(out_file.read_text())["config"]
    assert written["controller"]["speed"] == 0.02 and written["controller"]["overrun"] == pytest.approx(0.001)
    assert written["max_duration_s"] == 0.3 and written["perturbation"]["grasp_offset"] == 0.0
    assert written["perturbation"]["support_offset"] == trial_defaults().perturbation.support_offset
    assert load_config(trial_defaults(), text=json.dumps(written)).controller.speed == 0.02


def test_the_cell_is_built_from_the_tree(learned, task):
    from pbd_drake.execution.diagram import MakeExecutionDiagram
    from pbd_drake.learning.skill import Skill

    skill = Skill.load(learned[0])
    config = replace(ExecutionConfig(), controller=replace(ControllerConfig(), confirm_load=0.0), registration=None)
    cell = MakeExecutionDiagram(task, skill, config)
    dec = cell.systems["discrete_event_controller"]
    assert dec.config is config.controller and "support_registration" not in cell.systems
    assert not any(dec.GetInputPort(f"{side}_wrench").HasValue(dec.GetMyContextFromRoot(
        cell.diagram.CreateDefaultContext())) for side in ("left", "right"))     # confirm_load 0: not wired
