"""Drop vfix's compiled-kernel caches when any vfix source file changed.

numba checks a cached function against its own source file only (modification time and size):
a kernel whose cache is loaded still runs the machine code of the callees it was compiled with,
even after a callee in another file changed (numba issue #6845). After ``git pull`` in an
editable install, a stale caller would run old law code silently. So at ``import vfix`` this
module fingerprints every ``.py`` file of the package (path, mtime, size: a few milliseconds)
and, in each cache directory numba uses for vfix (``__pycache__`` beside the sources,
``$NUMBA_CACHE_DIR`` or numba's user-wide cache), deletes the compiled files (``*.nbi``,
``*.nbc``) when the fingerprint stored there (``vfix-sources.stamp``) differs. The next run
compiles afresh (``vfix: compiling control kernels, once, ~N s``). Unwritable or missing
directories are left alone.

The same directory (the one numba writes the package's own caches to) keeps
``vfix-compile-seconds.json``: the compile seconds of the last first run of each command on
this machine (:func:`record_compile_seconds`, :func:`compile_seconds`), the "~N s" of the
notice the next time the kernels are compiled afresh (after a source change).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

__all__ = [
    "SECONDS_NAME",
    "STAMP_NAME",
    "cache_is_cold",
    "compile_seconds",
    "invalidate_stale_caches",
    "record_compile_seconds",
    "source_fingerprint",
]

STAMP_NAME = "vfix-sources.stamp"
"""The file, in each cache directory, that holds the fingerprint its compiled files belong to."""

SECONDS_NAME = "vfix-compile-seconds.json"
"""The file (``{command: seconds}``) of the compile times measured by first runs."""

_ROOT = Path(__file__).resolve().parent


def source_fingerprint(root: Path) -> str:
    """SHA-1 over (relative path, mtime [ns], size) of every ``.py`` file under ``root``."""
    h = hashlib.sha1()
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d != "__pycache__")
        for name in sorted(filenames):
            if name.endswith(".py"):
                path = os.path.join(dirpath, name)
                st = os.stat(path)
                rel = os.path.relpath(path, root)
                h.update(f"{rel}\0{st.st_mtime_ns}\0{st.st_size}\n".encode())
    return h.hexdigest()


def _cache_dirs(source_dir: str) -> list[tuple[str, bool]]:
    """The directories numba may keep the caches of ``source_dir``'s modules in (its locators:
    in-tree ``__pycache__``, ``$NUMBA_CACHE_DIR``, the user-wide cache), each with whether to
    create it (and its stamp) when it does not exist yet: numba writes there first."""
    dirs = [(os.path.join(source_dir, "__pycache__"), True)]
    try:
        from numba.core import config
        from numba.core.caching import _CacheLocator
        from numba.misc.appdirs import AppDirs
    except ImportError:  # another numba layout: the in-tree cache only
        return dirs
    # numba's own rule for the per-directory subpath of the out-of-tree caches
    sub = _CacheLocator.get_suitable_cache_subpath(os.path.join(source_dir, "x.py"))
    if config.CACHE_DIR:
        dirs.append((os.path.join(config.CACHE_DIR, sub), True))
    user_wide = AppDirs(appname="numba", appauthor=False).user_cache_dir
    dirs.append((os.path.join(user_wide, sub), False))
    return dirs


def invalidate_stale_caches(root: Path | None = None) -> int:
    """Delete the compiled kernel files of the package at ``root`` (default: vfix itself) in
    every cache directory whose stamp is not the current :func:`source_fingerprint`, then stamp
    it. Returns the number of files deleted. Never raises for file-system reasons."""
    root = Path(__file__).resolve().parent if root is None else Path(root)
    try:
        fingerprint = source_fingerprint(root)
    except OSError:
        return 0
    deleted = 0
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames if d != "__pycache__"]
        if not any(n.endswith(".py") for n in filenames):
            continue
        for cache, create in _cache_dirs(dirpath):
            stamp = os.path.join(cache, STAMP_NAME)
            try:
                with open(stamp, encoding="ascii") as f:
                    if f.read().strip() == fingerprint:
                        continue
            except OSError:
                pass
            try:
                if create:
                    os.makedirs(cache, exist_ok=True)
                names = os.listdir(cache)
            except OSError:
                continue  # no cache here, or not ours to write
            try:
                for name in names:
                    if name.endswith((".nbi", ".nbc")):
                        os.unlink(os.path.join(cache, name))
                        deleted += 1
                tmp = f"{stamp}.{os.getpid()}"
                with open(tmp, "w", encoding="ascii") as f:
                    f.write(fingerprint + "\n")
                os.replace(tmp, stamp)  # atomic: concurrent imports agree on the stamp
            except OSError:
                continue
    return deleted


def _active_cache_dir(source_dir: str) -> str:
    """The directory numba writes the caches of ``source_dir``'s modules to first:
    ``$NUMBA_CACHE_DIR``'s subpath when that is set, else ``__pycache__`` beside the sources."""
    dirs = _cache_dirs(source_dir)
    try:
        from numba.core import config
    except ImportError:  # pragma: no cover - numba is a dependency
        return dirs[0][0]
    return dirs[1][0] if config.CACHE_DIR and len(dirs) > 1 else dirs[0][0]


def cache_is_cold(root: Path | None = None) -> bool:
    """True if the law kernels' cache directory (``control`` of the package at ``root``,
    default vfix) holds no compiled function: a fresh install, a new ``NUMBA_CACHE_DIR`` or a
    cache that :func:`invalidate_stale_caches` dropped. Unreadable counts as cold."""
    root = _ROOT if root is None else Path(root)
    try:
        names = os.listdir(_active_cache_dir(str(root / "control")))
    except OSError:
        return True
    return not any(n.endswith(".nbi") for n in names)


def _seconds_file(root: Path | None) -> str:
    return os.path.join(_active_cache_dir(str(_ROOT if root is None else Path(root))), SECONDS_NAME)


def compile_seconds(key: str, root: Path | None = None) -> float | None:
    """The compile seconds last recorded for ``key`` (a command such as ``"run paper-ex4"``)
    on this machine, or None (nothing recorded, or unreadable)."""
    try:
        with open(_seconds_file(root), encoding="utf-8") as f:
            value = json.load(f).get(key)
    except (OSError, ValueError, AttributeError):
        return None
    return float(value) if isinstance(value, (int, float)) and value > 0 else None


def record_compile_seconds(key: str, seconds: float, root: Path | None = None) -> None:
    """Record ``seconds`` [s] as the compile time of ``key``'s first run (atomic; never raises
    for file-system reasons)."""
    path = _seconds_file(root)
    try:
        with open(path, encoding="utf-8") as f:
            table = json.load(f)
        if not isinstance(table, dict):
            table = {}
    except (OSError, ValueError):
        table = {}
    table[key] = round(float(seconds), 1)
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        tmp = f"{path}.{os.getpid()}"
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(table, f, indent=0, sort_keys=True)
        os.replace(tmp, path)
    except OSError:
        pass
