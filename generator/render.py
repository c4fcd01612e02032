"""Pure deck rendering: ``render(engine, template, context) -> text``, the Jinja2 environment of each
engine's templates (``templates/lammps``, ``templates/liggghts``) and the header every deck starts with.
Templates hold syntax, Python the decisions (the plans in ``cdem.generator.loading`` and the lab tests).

Numbers are formatted here (``num``) so that a rendered deck is byte-stable for golden tests.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import jinja2

from cdem import __version__
from cdem.generator.deck_guard import safe_label

TEMPLATE_DIR = Path(__file__).resolve().parent.parent / "templates"
ENGINES = {"lammps": TEMPLATE_DIR / "lammps", "liggghts": TEMPLATE_DIR / "liggghts"}


def num(value: float) -> str:
    """Compact, round-trip-safe number text for decks."""
    if isinstance(value, (int,)) and not isinstance(value, bool):
        return str(value)
    text = f"{float(value):.10g}"
    return text


def environment(engine: str) -> jinja2.Environment:
    if engine not in ENGINES:
        known = ", ".join(sorted(ENGINES))
        raise KeyError(f"unknown engine {engine!r}; known engines: {known}")
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(ENGINES[engine])),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        autoescape=False,
    )


def header_context(stage: str, case_file: str, case_name: str, case_hash: str, seed: int) -> dict[str, Any]:
    return {
        "version": __version__,
        "stage": stage,
        "case_file": safe_label(Path(case_file).name),  # a user's file name: unsafe characters shown as '?'
        "case_name": safe_label(case_name),
        "case_hash": case_hash,
        "seed": seed,
    }


def render(engine: str, template: str, context: dict[str, Any]) -> str:
    return environment(engine).get_template(template).render(**context)
