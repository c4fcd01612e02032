"""Every subcommand and every argument of `cdem` has help (the documentation's command reference is that help;
tests/test_docs.py keeps the page in step)."""

from __future__ import annotations

from cdem.cli import build_parser


def test_every_argument_of_every_subcommand_has_help():
    import argparse

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = [
        f"{name} {a.dest}"
        for name, p in sub.choices.items()
        for a in p._actions
        if not isinstance(a, argparse._HelpAction) and not a.help
    ]
    assert missing == []
    assert all(p.description for p in sub.choices.values()), [n for n, p in sub.choices.items() if not p.description]
