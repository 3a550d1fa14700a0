"""Every option's help text reaches the user whole: `--help` of each command shows it word for
word. Rich markup eats a bare `[...]` (a "[default: 10]" in a help string once vanished from
`swarmhive campaign --help`), so this walks every command and every option."""

import re

import click
import pytest
import typer
from typer.testing import CliRunner

from swarmhive.cli import app


def _commands(group: click.Command, path=()):
    yield path, group
    for name, sub in getattr(group, "commands", {}).items():
        yield from _commands(sub, path + (name,))


COMMANDS = list(_commands(typer.main.get_command(app)))


def _words(text: str) -> str:
    return re.sub(r"\s+", " ", text).strip()


@pytest.mark.parametrize("path,command", COMMANDS, ids=[" ".join(p) or "swarmhive"
                                                         for p, _ in COMMANDS])
def test_help_shows_every_option_help_whole(path, command):
    shown = CliRunner().invoke(app, [*path, "--help"], terminal_width=1000,
                               env={"COLUMNS": "1000"})
    assert shown.exit_code == 0, shown.output
    rendered = _words(re.sub(r"[│╭╮╰╯─]", " ", shown.output))
    for param in command.params:
        help_text = getattr(param, "help", None)
        if help_text:
            assert _words(help_text.replace("\\[", "[")) in rendered, (param.name, rendered)


def test_campaign_help_names_its_defaults():
    shown = CliRunner().invoke(app, ["campaign", "--help"], terminal_width=1000,
                               env={"COLUMNS": "1000"})
    for default in ("[default: 0,0.5,1.0,1.5]", "[default: 10]", "[default: paper]"):
        assert default in shown.output
