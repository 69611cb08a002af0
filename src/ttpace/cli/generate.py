"""The ``ttpace`` parser, generated from the command tables of :mod:`ttpace.cli.commands`.

A command is declared once, as data (:class:`Command`): its file arguments with their roles
(input or output), the config keys its options set (:class:`Setting`), and any other option.
An option bound to a config key takes everything from the pydantic field of
:mod:`ttpace.params.config`: its type (a number, a comma-separated list of numbers, or text),
its choices (a ``Literal``), and its help (the field's description, its range and its default),
so that the command line and config.yaml cannot disagree and nothing is typed twice.

Such an option's parser default is None, not the field's default: the value is left to
:func:`ttpace.params.config.resolve`, where defaults < ``--settings`` < the options given.
"""

from __future__ import annotations

import argparse
import sys
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Annotated, Literal, get_args, get_origin

from ttpace.params import config as cfgmod

#: Roles of a file argument: the help groups them, so that ``--help`` says what is read and what written.
INPUT, OUTPUT = "input", "output"
_GROUP_TITLES = {INPUT: "input files", OUTPUT: "output files"}
SETTINGS_TITLE = "configuration (defaults < --settings < these options)"


@dataclass(frozen=True)
class Arg:
    """One argument as argparse takes it: ``flags`` and its keywords (``options``: required,
    nargs, type, choices, action, metavar, default). ``help`` may be a function, called when
    the parser is built (a list of names kept elsewhere). ``exclusive``: one of the command's
    required mutually exclusive group (exactly one of them is given)."""

    flags: tuple[str, ...]
    help: str | Callable[[], str]
    role: str | None = None
    options: Mapping = field(default_factory=dict)
    exclusive: bool = False

    def but(self, help=None, **options) -> Arg:
        """This argument with another help or other argparse keywords (``required``...)."""
        return replace(self, help=self.help if help is None else help, options={**self.options, **options})


def input_file(*flags, help, exclusive=False, **options) -> Arg:
    return Arg(flags, help, INPUT, options, exclusive)


def output_file(*flags, help, exclusive=False, **options) -> Arg:
    return Arg(flags, help, OUTPUT, options, exclusive)


def option(*flags, help, exclusive=False, **options) -> Arg:
    return Arg(flags, help, None, options, exclusive)


@dataclass(frozen=True)
class Setting:
    """An option that sets a dotted config key (``--n`` sets ``optimizer.tree.n``)."""

    option: str
    key: str
    metavar: str | None = None

    @property
    def dest(self) -> str:
        return self.option.lstrip("-").replace("-", "_")


@dataclass(frozen=True)
class Command:
    """A subcommand: ``handler(args)`` runs it (inside :func:`ttpace.cli.main.main`)."""

    name: str
    handler: Callable
    help: str
    files: list[Arg] = field(default_factory=list)
    config_keys: list[Setting] = field(default_factory=list)
    extra: list[Arg] = field(default_factory=list)


# ------------------------------------------------------------------ parsing


class _HelpFormatter(argparse.HelpFormatter):
    """A help is printed as written unless it asks for argparse's ``%(default)s`` and kin: a
    config key's description with a percent sign ("90 % of the races", robust.objective's)
    went to argparse as a format and every ``ttpace optimize --help`` failed with "%o format:
    an integer is required"."""

    def _expand_help(self, action):
        text = self._get_help_string(action)
        return super()._expand_help(action) if "%(" in text else text


class Parser(argparse.ArgumentParser):
    """Usage mistakes are one line and exit status 2, like every other bad input."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)

    #: Names of the pipeline's steps: ``ttpace study`` (a command before they moved under
    #: ``ttpace step``) is told where the step is.
    step_names: tuple[str, ...] = ()

    def error(self, message):
        command = self.prog.removeprefix("ttpace").strip()
        moved = next((name for name in self.step_names if f"invalid choice: {name!r}" in message), None)
        if moved:
            message += f"; {moved} is a step of the pipeline: ttpace step {moved}"
        print(f"ttpace: error: {command + ': ' if command else ''}{message} (see --help)", file=sys.stderr)
        sys.exit(2)


def floats(text):
    """A comma-separated list of numbers (``--levels 350,400,450``)."""
    try:
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None


def ints(text):
    """A comma-separated list of whole numbers (``--ns 100,300``)."""
    try:
        return [int(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, got {text!r}") from None


def _bare(annotation):
    """The annotation without ``Annotated[...]`` and without an optional's ``None``."""
    if get_origin(annotation) is Annotated:
        return _bare(get_args(annotation)[0])
    if get_origin(annotation) in (typing.Union, types.UnionType):
        kinds = [k for k in get_args(annotation) if k is not type(None)]
        if len(kinds) == 1:
            return _bare(kinds[0])
    return annotation


def option_type(annotation) -> tuple[Callable | None, list | None]:
    """(argparse type, choices) of a config field's annotation."""
    bare = _bare(annotation)
    if get_origin(bare) is Literal:
        return None, list(get_args(bare))
    if get_origin(bare) in (list, tuple):
        items = {_bare(k) for k in get_args(bare) if k is not Ellipsis}
        if items == {int}:
            return ints, None
        if items <= {int, float}:
            return floats, None
    if bare in (int, float, str):
        return bare, None
    raise TypeError(f"no command-line type for a config field of {annotation}")


_BOUNDS = (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))


def _bounds(metadata) -> list[str]:
    return [f"{sign} {getattr(m, name):g}" for m in metadata for name, sign in _BOUNDS
            if getattr(m, name, None) is not None]


def value_range(info) -> str:
    """The field's range as help says it: ``> 0, <= 1000``; for a list, ``each >= 0, <= 60``."""
    said = _bounds(info.metadata)
    bare = _bare(info.annotation)
    item = next(iter(get_args(bare)), None) if get_origin(bare) in (list, tuple) else None
    if get_origin(item) is Annotated:  # list[Annotated[float, Field(gt=0)]]: the bounds of each item
        # pydantic keeps Field(...) as a FieldInfo holding the bounds, annotated_types' Gt(0) as itself
        each = [b for meta in get_args(item)[1:] for b in _bounds(getattr(meta, "metadata", [meta]))]
        said += [f"each {', '.join(each)}"] if each else []
    return ", ".join(said)


def setting_help(key: str) -> str:
    info = cfgmod.field_info(key)
    default = cfgmod.default(key)
    shown = ",".join(map(str, default)) if isinstance(default, (list, tuple)) else default
    limits = value_range(info)
    return f"{info.description} ({'range ' + limits + '; ' if limits else ''}default: {shown}; config key {key})"


def setting_arguments(setting: Setting) -> dict:
    """The argparse keywords of a config-bound option, all from its field."""
    kind, choices = option_type(cfgmod.field_info(setting.key).annotation)
    return {"type": kind, "choices": choices, "default": None, "metavar": setting.metavar, "dest": setting.dest,
            "help": setting_help(setting.key)}


def _add_command(sub, command: Command):
    p = sub.add_parser(command.name, help=command.help, description=command.help)
    groups = {role: p.add_argument_group(title) for role, title in _GROUP_TITLES.items()}
    exclusive = None
    for arg in [*command.files, *command.extra]:
        if arg.exclusive:
            exclusive = exclusive or p.add_mutually_exclusive_group(required=True)
            where = exclusive
        else:
            where = groups.get(arg.role, p)
        where.add_argument(*arg.flags, help=arg.help() if callable(arg.help) else arg.help, **arg.options)
    if command.config_keys:
        settings = p.add_argument_group(SETTINGS_TITLE)
        for setting in command.config_keys:
            settings.add_argument(setting.option, **setting_arguments(setting))
    p.set_defaults(func=command.handler, _config_keys={s.dest: (s.option, s.key) for s in command.config_keys})
    return p


def build_parser(commands: list[Command], steps: list[Command]) -> Parser:
    """``ttpace COMMAND``: the user's ``commands``; ``ttpace step NAME``: the pipeline's ``steps``."""
    from ttpace import __version__

    p = Parser(prog="ttpace", description="Time-trial pacing: courses, riders, race plans and their studies. "
               "The commands below are tools for your own files, `ttpace COMMAND --help` for the options of "
               "one; the pipeline's own steps are under `ttpace step` (`ttpace step --help` lists them).")
    p.add_argument("-v", "--verbose", action="store_true", help="show informational messages too")
    p.add_argument("--version", action="version", version=f"ttpace {__version__}")
    p.step_names = tuple(command.name for command in steps)
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    for command in commands:
        _add_command(sub, command)
    step = sub.add_parser("step", help="a step of the pipeline, run by hand (`ttpace step --help` lists them)",
                          description="The steps the pipeline (Snakemake) runs, each runnable by hand; "
                          "`ttpace step NAME --help` for the options of one.")
    in_step = step.add_subparsers(dest="step", required=True, parser_class=Parser, metavar="NAME",
                                  help="the step to run")
    for command in steps:
        _add_command(in_step, command)
    return p
