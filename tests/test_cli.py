"""The command line generated from the command tables (ttpace.cli.commands, ttpace.cli.generate).

Every option bound to a config key must be what the key's pydantic field says (type, choices,
default, help), whoever edits the tables or the parser; ``ttpace --help`` lists the user's
commands and ``ttpace step --help`` the pipeline's steps, and building the parser imports none
of the heavy stage modules."""

import argparse
import subprocess
import sys
from typing import Literal, get_args, get_origin

import pytest

from ttpace.cli.commands import COMMANDS, STEPS, STUDY_KINDS
from ttpace.cli.generate import option_type
from ttpace.cli.handlers import config_of
from ttpace.cli.main import build_parser, main
from ttpace.params import config as C

#: What `ttpace --help` offers (the user's tools) and what `ttpace step --help` lists (the
#: pipeline's own steps), written out: a command added or moved is a decision, seen here.
USER_COMMANDS = ["course", "fit", "mmp", "aero", "optimize", "team", "bound", "simulate", "forecast", "export",
                 "validate"]
PIPELINE_STEPS = ["riders-report", "study", "plot-strategies", "plot-plan-vs-curve", "laps", "convergence",
                  "convergence-gather", "race-plan", "plan-page", "team-page", "rider-assumptions", "validation-gather",
                  "studies-tables", "robust-report", "plans-table", "bound-study", "team-squad-chunk", "team-study",
                  "report-index"]


def _subcommands(parser):
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices


def _parsers():
    """(command as typed, its parser) for every command and every step."""
    commands = _subcommands(build_parser())
    steps = _subcommands(commands["step"])
    return [(name, commands[name]) for name in USER_COMMANDS] + [(f"step {name}", steps[name])
                                                                   for name in PIPELINE_STEPS]


def _bound_options():
    """(command, parser, action, option, config key) of every option that sets a config key."""
    found = []
    for name, parser in _parsers():
        keys = parser.get_default("_config_keys")
        for action in parser._actions:
            if action.dest in keys:
                option, key = keys[action.dest]
                found.append(pytest.param(parser, action, option, key, id=f"{name} {option}"))
    return found


def _shown(value):
    return ",".join(map(str, value)) if isinstance(value, (list, tuple)) else str(value)


def test_the_commands_are_the_users_and_the_steps_the_pipelines():
    assert [c.name for c in COMMANDS] == USER_COMMANDS
    assert [c.name for c in STEPS] == PIPELINE_STEPS


@pytest.mark.parametrize("argv, names", [([], USER_COMMANDS + ["step"]), (["step"], PIPELINE_STEPS)])
def test_help_lists_exactly_the_commands(argv, names, capsys):
    assert main([*argv, "--help"]) == 0
    text = capsys.readouterr().out
    listed = [line.split()[0] for line in text.split("positional arguments:")[1].split("options:")[0].splitlines()
              if line.startswith("    ") and not line.startswith("     ")]
    assert listed == names


def test_a_step_called_as_a_command_is_told_where_it_is(capsys):
    assert main(["study", "rain"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "study is a step of the pipeline: ttpace step study" in err


@pytest.mark.parametrize("parser, action, option, key", _bound_options())
def test_a_config_option_is_its_field(parser, action, option, key):
    """Type, choices, default and help of the option, from the field and nothing else."""
    info = C.field_info(key)
    default = C.default(key)
    annotation = info.annotation
    # The value is left to the config (defaults < --settings < options), and help shows the field's.
    assert action.default is None
    assert info.description in action.help and f"default: {_shown(default)}; config key {key}" in action.help
    literal = get_origin(annotation) is Literal
    assert action.choices == (list(get_args(annotation)) if literal else None)
    convert = action.type or str
    if literal:
        assert action.type is None
    elif default is not None:
        assert convert(_shown(default)) == (list(default) if isinstance(default, tuple) else default)
        assert type(convert(_shown(default))) is type(list(default) if isinstance(default, tuple) else default)
    elif key in ("bound.grid_m", "team.time_budget_s", "team.squad_time_budget_s"):  # a number, null by default
        assert convert("1.5") == 1.5
    else:  # power_w, stretch_m: a list of numbers, null by default
        assert convert("1.5,2.5") == [1.5, 2.5]
    if isinstance(default, int) and not isinstance(default, bool):
        with pytest.raises((ValueError, argparse.ArgumentTypeError)):
            convert("1.5")  # a whole number is asked


@pytest.mark.parametrize("parser, action, option, key", _bound_options())
def test_a_config_option_sets_its_key(parser, action, option, key):
    """Parsed with the command's required arguments, the option given lands on its key and
    the others keep the config's defaults."""
    info = C.field_info(key)
    literal = get_origin(info.annotation) is Literal
    value = get_args(info.annotation)[-1] if literal else _sample(C.default(key), key)
    argv = _required_argv(parser) + [option, _shown(value)]
    args = parser.parse_args(argv)
    cfg = config_of(args)
    assert C.get(cfg, key) == (tuple(value) if isinstance(C.get(cfg, key), tuple) else value)
    untouched = C.Config().model_dump()
    given = cfg.model_dump()
    _drop(untouched, key)
    _drop(given, key)
    assert given == untouched


def _sample(default, key):
    """A value of the field's kind other than its default, within its range."""
    if key == "studies.missed_targets.stretch_m":
        return [100.0, 200.0]
    if key == "optimizer.levels.power_w":
        return [300.0, 400.0]
    if key == "bound.grid_m":
        return 50.0
    if key in ("team.time_budget_s", "team.squad_time_budget_s"):  # a wall-time cap, off (null) by default
        return 30.0
    if key == "optimizer.tree.k":
        return 5
    if key == "robust.objective":  # a pattern, not any text: deterministic, expected or pNN
        return "p75"
    if isinstance(default, bool):
        raise AssertionError(f"{key}: no true/false options expected")
    if isinstance(default, int):
        return default + 1
    if isinstance(default, float):  # the highest level stays above the lowest
        return default * 1.5 if key.endswith("high_cp_fraction") else default / 2
    if isinstance(default, list):
        return default[:1]
    if isinstance(default, str):
        return default + "-elsewhere"
    raise AssertionError(f"{key}: no sample for {default!r}")


def _drop(tree, key):
    *parents, last = key.split(".")
    for part in parents:
        tree = tree[part]
    del tree[last]


def _required_argv(parser):
    argv = []
    for action in parser._actions:
        if action.option_strings and action.required:
            argv += [action.option_strings[0], "x"]
        elif not action.option_strings and action.nargs != 0 and not isinstance(action, argparse._HelpAction):
            argv.insert(0, action.choices[0] if action.choices else "x")
    for group in parser._mutually_exclusive_groups:  # one of a required group (validate's riders)
        if group.required:
            argv += [group._group_actions[0].option_strings[0], "x"]
    return argv


def test_every_config_type_maps_to_an_option_type():
    """A new field a command binds is refused at build time where no type fits (no silent str)."""
    assert option_type(C.field_info("optimizer.method").annotation) == (None, ["best", "tree"])
    with pytest.raises(TypeError):
        option_type(dict[str, float])


def test_study_kinds_are_the_studies():
    from ttpace.analysis.studies import KINDS

    assert STUDY_KINDS == list(KINDS)


def test_help_imports_no_stage_module():
    """`ttpace --help` stays fast: the handlers import the stages (numba, pandas, matplotlib)
    only when a command runs."""
    code = ("import sys\nfrom ttpace.cli.main import build_parser\nbuild_parser().format_help()\n"
            "print(' '.join(sorted(sys.modules)))")
    loaded = set(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
                 .stdout.split())
    heavy = {"numba", "pandas", "matplotlib", "scipy", "pyarrow", "lmfit", "ttpace.model.race_model",
             "ttpace.planning.plans", "ttpace.analysis.studies", "ttpace.outputs.plots"}
    assert not heavy & loaded


def test_every_commands_help_is_printed(capsys):
    """`ttpace optimize --help` failed ("%o format: an integer is required, not dict"): a config
    key's description with a percent sign in it went to argparse as a format. Every command's
    and step's help prints, the percent sign as written."""
    def commands(parser, prefix=()):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    yield (*prefix, name)
                    yield from commands(sub, (*prefix, name))

    for argv in commands(build_parser()):
        assert main([*argv, "--help"]) == 0, argv  # main returns argparse's exit code
        capsys.readouterr()
    assert main(["optimize", "--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "the time beaten in 90 % of the scenarios" in out  # robust.objective's, as written
