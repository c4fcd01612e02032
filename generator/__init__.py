"""Case model, specimen generation and deck rendering (engine-independent, no engine import)."""
