"""Output directories that never lie: written into a temporary sibling, then renamed into place.

A run's files (``log.npz``, ``metrics.json``, figures) are written into a fresh hidden
directory next to the requested one (``<parent>/.<name>.vfix-tmp-<pid>-<n>``), created *before*
the simulation starts (so an unwritable location is refused before any work is done). Only a
complete set of files is moved into place, by :func:`os.replace` of the directory: a reader sees
either the previous run, or the new one, never a mixture; a failed write leaves the previous
run untouched and no partial file behind.

An existing ``--out`` is only replaced if it is empty, or if it holds a previous vfix run
(``metrics.json`` and nothing but files vfix writes) and ``force`` is given. Anything else
(a directory with other files, a file) is refused: vfix never deletes what it did not write.
"""

from __future__ import annotations

import itertools
import os
import shutil
from pathlib import Path

from vfix.errors import ConfigurationError

__all__ = ["RUN_FILE_SUFFIXES", "OutputDir"]

RUN_FILE_SUFFIXES = (".npz", ".json", ".png", ".pdf")
"""Suffixes of the files a vfix run writes (an existing run directory holds only these)."""

_counter = itertools.count()


def _is_previous_run(path: Path) -> tuple[bool, str]:
    """(True, "") if ``path`` holds only a vfix run's files; else (False, a foreign entry)."""
    entries = sorted(path.iterdir())
    for e in entries:
        if not e.is_file() or e.suffix not in RUN_FILE_SUFFIXES:
            return False, e.name
    if not (path / "metrics.json").is_file():
        return False, entries[0].name if entries else ""
    return True, ""


class OutputDir:
    """A run's output directory, staged in a temporary sibling (module docstring).

    Args:
        out: the requested output directory (``--out``); ``''`` is refused.
        force: replace an existing previous vfix run in ``out``.

    Attributes:
        final: the requested directory (absolute).
        staging: the temporary sibling the files are written to (exists after
            :meth:`prepare`, renamed to ``final`` by :meth:`commit`).

    Raises:
        ConfigurationError: an empty path, a path that is a file, a non-empty directory that
            is not a previous run (or one without ``force``), or an unwritable location.
    """

    def __init__(self, out: str | os.PathLike[str], *, force: bool = False) -> None:
        text = os.fspath(out)
        if not text.strip():
            raise ConfigurationError(
                "--out must name a directory, got '' (give e.g. --out out/run1)",
                name="--out",
                value=text,
            )
        self.final = Path(text).expanduser().absolute()
        self.force = bool(force)
        self.staging: Path | None = None
        self._check_target()

    def _check_target(self) -> None:
        f = self.final
        if f.exists() and not f.is_dir():
            raise ConfigurationError(
                f"--out {str(f)!r} is an existing file, not a directory: give another --out",
                name="--out",
                value=str(f),
            )
        if f.is_dir() and any(f.iterdir()):
            ok, foreign = _is_previous_run(f)
            if not ok:
                raise ConfigurationError(
                    f"--out {str(f)!r} is a non-empty directory that is not a vfix run "
                    f"(it holds {foreign!r}); vfix does not delete files it did not write: "
                    "give a new or empty directory",
                    name="--out",
                    value=str(f),
                )
            if not self.force:
                raise ConfigurationError(
                    f"--out {str(f)!r} holds a previous run: pass --force to replace it "
                    "(atomically, after the new run is written) or give another --out",
                    name="--out",
                    value=str(f),
                )

    def prepare(self) -> Path:
        """Create the staging directory (and the parents of ``final``); probe that it is
        writable. Returns the staging path."""
        parent = self.final.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            staging = parent / f".{self.final.name}.vfix-tmp-{os.getpid()}-{next(_counter)}"
            staging.mkdir()
            probe = staging / ".probe"
            with probe.open("wb") as fh:
                fh.write(b"vfix")
            probe.unlink()
        except OSError as exc:
            raise ConfigurationError(
                f"cannot write the output next to --out {str(self.final)!r}: "
                f"{exc.strerror or exc} (choose a writable location)",
                name="--out",
                value=str(self.final),
            ) from exc
        self.staging = staging
        return staging

    def commit(self) -> Path:
        """Move the staged files into place (replacing an empty dir or a previous run).

        The previous run is first renamed aside and only deleted once the new directory is in
        place. Returns ``final``.
        """
        if self.staging is None:
            raise ConfigurationError("OutputDir.commit() before prepare()", name="staging")
        f = self.final
        old: Path | None = None
        if f.is_dir():
            if any(f.iterdir()):
                self._check_target()  # still only a previous run, and force given
                old = f.parent / f".{f.name}.vfix-old-{os.getpid()}-{next(_counter)}"
                os.replace(f, old)
            else:
                f.rmdir()
        try:
            os.replace(self.staging, f)
        except OSError:
            if old is not None:
                os.replace(old, f)
            raise
        self.staging = None
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return f

    def discard(self) -> None:
        """Remove the staging directory and everything in it (``final`` is left untouched)."""
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None
