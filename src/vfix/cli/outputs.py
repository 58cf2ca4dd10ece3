"""Output directories that never lie (moved to :mod:`vfix.scenarios.outputs`; this name is
kept)."""

from vfix.scenarios.outputs import RUN_FILE_SUFFIXES, OutputDir

__all__ = ["RUN_FILE_SUFFIXES", "OutputDir"]
