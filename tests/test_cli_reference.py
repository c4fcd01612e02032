"""README's command reference is the parser's own help, every subcommand with help for every argument."""

from __future__ import annotations

from pathlib import Path

from cdem.cli import build_parser, command_reference

README = Path(__file__).resolve().parent.parent / "README.md"


def test_readme_holds_the_help_of_every_subcommand():
    assert command_reference() in README.read_text(encoding="utf-8"), (
        "README's command reference is stale: regenerate it with cdem.cli.command_reference()")


def test_every_argument_of_every_subcommand_has_help():
    import argparse

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = [f"{name} {a.dest}" for name, p in sub.choices.items() for a in p._actions
               if not isinstance(a, argparse._HelpAction) and not a.help]
    assert missing == []
    assert all(p.description for p in sub.choices.values()), [n for n, p in sub.choices.items() if not p.description]
