"""The command line's package: one module per command, light to import, one flag table."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

import modworm.cli as cli
from modworm.cli._flags import SPEC_FLAGS

HEAVY = ("numpy", "jax", "xarray")


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


def test_import_and_every_help_load_no_heavy_package():
    """``import modworm.cli`` and ``modworm [COMMAND] --help`` import no NumPy, JAX or
    xarray: the command modules load them when the command runs."""
    code = f"""
import contextlib, io, sys
import modworm.cli
assert not [m for m in {HEAVY!r} if m in sys.modules], "import"
from modworm.cli import _parser, main
for argv in [[], *([name] for name in _parser()._subparsers._group_actions[0].choices)]:
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            main([*argv, "--help"])
        except SystemExit:
            pass
print(sorted(m for m in {HEAVY!r} if m in sys.modules))
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]"


def test_python_m_modworm_cli_runs_the_command():
    p = subprocess.run([sys.executable, "-m", "modworm.cli", "--version"], capture_output=True,
                       text=True)  # fmt: skip
    assert p.returncode == 0 and p.stdout.startswith("modworm "), p.stderr


@pytest.mark.parametrize("command", cli.COMMANDS, ids=lambda m: m.__name__.rsplit(".", 1)[-1])
def test_every_command_module_has_examples_a_parser_and_a_handler(command):
    assert command.EXAMPLES.startswith("examples:\n")
    assert callable(command.add_parser) and callable(command.run)
    sub = argparse.ArgumentParser().add_subparsers()
    command.add_parser(sub)
    assert sub.choices  # it added its command


def test_the_commands_are_listed_in_the_order_of_the_help():
    assert list(_subcommands(cli._parser())) == [
        "simulate", "connectome", "muscle-map", "plot", "neurons", "animate", "run",
        "scenario", "explore", "bench", "analyze", "survey", "results", "ensemble", "export", "fit",
        "validate", "report", "variations",
    ]  # fmt: skip


def test_spec_flags_name_the_dest_argparse_gives_them():
    """Each flag of the spec table is a flag of ``run`` or ``simulate neural``, with the
    ``dest`` the table reads."""
    commands = _subcommands(cli._parser())
    parsers = [commands["run"], _subcommands(commands["simulate"])["neural"]]
    dests = {}
    for p in parsers:
        for a in p._actions:
            for option in a.option_strings:
                dests.setdefault(option, set()).add(a.dest)
    for f in SPEC_FLAGS:
        assert dests.get(f.flag) == {f.dest}, f.flag
