"""The last gate before an engine: every deck line must be one the toolkit could have written.

Decks are rendered from validated values only, and every name or path that reaches one is
restricted to a safe set (``safe_label``). This module checks the result once more, line by line,
right before the engine sees it, so that no case file, path, ``--set`` value or CSV can become an
engine command:

* the text holds printable ASCII and ``\\n`` only: no control character (``\\r``, ``\\v``, ``\\f``,
  ``\\x1c``-``\\x1f``, ...) and no Unicode line separator (``\\x85``, ``\\u2028``, ``\\u2029``), which
  Python's ``str.splitlines`` or the engine would treat as a line break;
* each command's first word is one of the commands the toolkit's decks use (``ALLOWED``);
* no word names a command or style that runs programs, reads other files or changes the deck's
  flow (``FORBIDDEN``: ``shell``, ``include``, ``python``, ``getenv``, ``jump``, ...), and no file
  argument is absolute or climbs out of the run folder (``..``).
"""

from __future__ import annotations

import re

from cdem.errors import DeckRefused
from cdem.paths import PLUGIN_FILE

# first words of every command the rendered decks and the runner send, per engine
ALLOWED = {
    "LAMMPS": frozenset(
        {
            "atom_modify",
            "atom_style",
            "bond_coeff",
            "bond_style",
            "boundary",
            "cdem_ghosts",
            "comm_modify",
            "compute",
            "create_atoms",
            "create_bonds",
            "create_box",
            "delete_atoms",
            "delete_bonds",
            "displace_atoms",
            "dump",
            "dump_modify",
            "fix",
            "fix_modify",
            "group",
            "mass",
            "neigh_modify",
            "neighbor",
            "newton",
            "pair_coeff",
            "pair_style",
            "plugin",
            "processors",
            "read_data",
            "read_restart",
            "region",
            "reset_timestep",
            "run",
            "set",
            "special_bonds",
            "thermo",
            "thermo_modify",
            "thermo_style",
            "timestep",
            "uncompute",
            "undump",
            "unfix",
            "units",
            "variable",
            "velocity",
            "write_data",
            "write_dump",
            "write_restart",
        }
    ),
    "LIGGGHTS": frozenset(
        {
            "atom_modify",
            "atom_style",
            "boundary",
            "comm_modify",
            "communicate",
            "compute",
            "create_box",
            "dump",
            "dump_modify",
            "fix",
            "fix_modify",
            "group",
            "hard_particles",
            "neigh_modify",
            "neighbor",
            "newton",
            "pair_coeff",
            "pair_style",
            "processors",
            "region",
            "run",
            "set",
            "thermo",
            "thermo_modify",
            "thermo_style",
            "timestep",
            "uncompute",
            "undump",
            "unfix",
            "units",
            "variable",
        }
    ),
}

# words no deck of the toolkit needs, anywhere on a line: they run programs, read or write other
# files, or change the flow of the input
FORBIDDEN = frozenset(
    {
        "shell",
        "include",
        "python",
        "getenv",
        "jump",
        "label",
        "next",
        "print",
        "log",
        "echo",
        "quit",
        "clear",
        "timer",
        "mdi",
        "message",
        "partition",
        "write_coeff",
        "atomfile",
    }
)
# the variable styles the decks use: formulas and numbers, nothing read from files or the environment
VARIABLE_STYLES = frozenset({"equal", "atom", "vector", "index", "internal", "delete"})
# run N [upto] [pre yes|no] [post yes|no]: no 'every ... command' (it would run further commands)
_RUN = re.compile(r"run (\d+|\$\{[A-Za-z0-9_]+\})( upto)?( pre (yes|no))?( post (yes|no))?")
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")

# a deck is printable ASCII and newlines only
_SAFE_TEXT = re.compile(r"[\x20-\x7e\n]*")
_WORD = re.compile(r"[^\s]+")

# names and paths that may appear in a deck (comments included)
SAFE_LABEL = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,127}")


def safe_label(text: str) -> str:
    """``text`` if it is a safe deck word (letters, digits, ``_ . + -``), else the same with every
    other character replaced by ``?`` (for comments naming a user's file)."""
    if SAFE_LABEL.fullmatch(text):
        return text
    return re.sub(r"[^A-Za-z0-9_.+-]", "?", text)[:128] or "?"


def _describe(ch: str) -> str:
    return f"U+{ord(ch):04X}"


def check_text(text: str, engine: str, name: str) -> None:
    """Refuse a deck whose text holds anything but printable ASCII and newlines (before any line runs)."""
    if not _SAFE_TEXT.fullmatch(text):
        for number, line in enumerate(text.split("\n"), start=1):
            bad = next((c for c in line if not ("\x20" <= c <= "\x7e")), None)
            if bad is not None:
                raise DeckRefused(
                    engine,
                    f"character {_describe(bad)} (only printable ASCII may appear in a deck)",
                    where=f"{name}:{number}",
                    deck_line=line.encode("unicode_escape").decode("ascii"),
                )


def check_command(line: str, engine: str, where: str = "", trusted_plugin: str | None = None) -> None:
    """Refuse one command (comments stripped, continuation lines joined) the toolkit could not have written.

    ``plugin load`` takes the run folder's copy of the bond plugin (``cdem.paths.PLUGIN_FILE``) or
    ``trusted_plugin``, the absolute path of the toolkit's own build, which only the engine wrapper passes
    (``cdem doctor`` and the plugin's tests load the build in place)."""
    if not _SAFE_TEXT.fullmatch(line) or "\n" in line:
        bad = next(c for c in line if not ("\x20" <= c <= "\x7e"))
        raise DeckRefused(
            engine,
            f"character {_describe(bad)} (only printable ASCII may appear in a deck)",
            where=where,
            deck_line=line.encode("unicode_escape").decode("ascii"),
        )
    code = line.split("#", 1)[0]
    words = _WORD.findall(code)
    if not words:
        return
    allowed = ALLOWED[engine]
    if words[0] not in allowed:
        raise DeckRefused(
            engine, f"command {words[0]!r} is not one the toolkit's decks use", where=where, deck_line=line
        )
    for word in words:
        low = word.lower().strip("'\"")
        if low in FORBIDDEN or low.startswith(("python", "shell")):
            raise DeckRefused(engine, f"word {word!r} is not allowed in a deck", where=where, deck_line=line)
        if (low.startswith("/") or low.startswith("~") or "../" in low or low == "..") and not _own_plugin(
            words, trusted_plugin
        ):
            raise DeckRefused(
                engine,
                f"path {word!r} leaves the run folder (decks use relative paths only)",
                where=where,
                deck_line=line,
            )
    if words[0] == "variable":
        if len(words) < 3 or words[2] not in VARIABLE_STYLES:
            raise DeckRefused(
                engine,
                f"variable style {words[2] if len(words) > 2 else ''!r} is not one the toolkit's "
                f"decks use ({', '.join(sorted(VARIABLE_STYLES))})",
                where=where,
                deck_line=line,
            )
        if words[2] == "index" and not all(_NUMBER.fullmatch(w) for w in words[3:]):
            raise DeckRefused(engine, "variable index: numbers only", where=where, deck_line=line)
    if words[0] == "run" and not _RUN.fullmatch(" ".join(words)):
        raise DeckRefused(engine, "run: only 'run N [upto] [pre yes|no] [post yes|no]'", where=where, deck_line=line)
    if words[0] == "plugin" and not (
        len(words) == 3 and words[1] == "load" and (words[2] == PLUGIN_FILE or _own_plugin(words, trusted_plugin))
    ):
        raise DeckRefused(
            engine, "plugin: only 'plugin load <file>.so' of the toolkit's bond plugin", where=where, deck_line=line
        )


def _own_plugin(words: list[str], trusted_plugin: str | None) -> bool:
    """``plugin load <trusted_plugin>``: the toolkit's own built library, loaded in place."""
    return (
        trusted_plugin is not None
        and words[:2] == ["plugin", "load"]
        and len(words) == 3
        and words[2] == trusted_plugin
    )


def deck_commands(text: str, engine: str, name: str, trusted_plugin: str | None = None) -> list[tuple[int, str]]:
    """(first line number, command) of every command of a checked deck; '&' continues a line.

    Lines are split on ``\\n`` only, after ``check_text`` has made sure no other line break exists."""
    check_text(text, engine, name)
    out: list[tuple[int, str]] = []
    pending, start = "", 0
    for number, raw in enumerate(text.split("\n"), start=1):
        line = raw.split("#", 1)[0].rstrip()
        if not pending:
            start = number
        if line.endswith("&"):
            pending += line[:-1] + " "
            continue
        command = " ".join((pending + line).split())
        pending = ""
        if command:
            check_command(command, engine, f"{name}:{start}", trusted_plugin)
            out.append((start, command))
    if pending.strip():
        raise DeckRefused(
            engine, "the deck ends inside a continued line ('&')", where=f"{name}:{start}", deck_line=pending
        )
    return out
