"""concrete-dem: a discrete-element laboratory for concrete (command ``cdem``).

``cdem.load_case``, ``cdem.running`` and ``cdem.open_run`` are the Python API (``cdem.api``); they are looked up
when first used, so that ``import cdem`` stays light (the engine and the plots load only when asked for).
"""

__version__ = "0.1.0"

_API = ("load_case", "run", "open_run", "Run")


def __getattr__(name: str):
    if name in _API:
        import importlib  # the application layer, imported on first use (tests/test_layers.py allows this one)

        return getattr(importlib.import_module("cdem.api"), name)
    raise AttributeError(f"module 'cdem' has no attribute {name!r}")
