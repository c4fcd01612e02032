"""Readers, analyses and reports of run folders (no engine import)."""
