"""Manifolds fitted to data files at scenario load time (``[[manifold]] type = "fit"``).

A ``fit`` table names a data file and a fit; the fit runs when the scenario is built::

    [[manifold]]
    type = "fit"
    data = "seam.csv"      # relative to the scenario file
    fit = "curve"          # curve | surface | plane | sphere | cylinder
    scale = 1e-3           # the file is in millimetres
    smoothing = 1e-4       # any keyword of the fit function (vfix.geometry.fit_curve, ...)
    orientation = [0.0, 0.785, 3.04]

Data files: ``.csv``/``.txt``/``.xyz`` (three numeric columns; ``#`` comments and a header
line allowed), ``.npy`` (an (N, 3) array), ``.npz`` (key ``points``), or a mesh
(``.stl``/``.obj``/``.ply``, extra ``vfix[mesh]``) whose faces are sampled by area
(``samples`` points, seed ``sample_seed``) after an optional ``[manifold.region]`` selection
(``box``, ``seed`` + ``radius``, ``group`` = the index of a face group split at ``angle``°).

Cache: while :data:`FIT_CACHE` holds a directory (``vfix run`` sets ``OUT/fits``), each fit is
stored there as a plain manifold table (``fit-<hash>.toml``, the hash of the data file's bytes
and of the table) and reused by later builds with the same data and options.
:func:`manifold_table` writes the table of a fitted manifold (also used by ``vfix fit``).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import tomllib
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from pathlib import Path
from typing import Any

import numpy as np

from vfix.errors import ConfigurationError, ScenarioError
from vfix.scenarios.construct import construct
from vfix.scenarios.reader import Table

__all__ = [
    "FIT_CACHE",
    "FIT_KINDS",
    "build_fit",
    "fit_cache",
    "manifold_table",
    "read_points",
    "to_toml",
]

logger = logging.getLogger(__name__)

FIT_KINDS = ("curve", "surface", "plane", "sphere", "cylinder")
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb", ".gltf")
FIT_CACHE: ContextVar[Path | None] = ContextVar("FIT_CACHE", default=None)
"""Directory for cached fits (None: fit at every build)."""
_OWN_KEYS = ("type", "fit", "data", "scale", "region", "samples", "sample_seed", "cache")
_PATCH_KEYS = ("name", "feasible_side", "motion")
_VERSION = 1  # bump when a fit's algorithm changes (invalidates cached fits)


@contextlib.contextmanager
def fit_cache(directory: str | Path | None) -> Iterator[None]:
    """Cache the fits of scenarios built inside this block in ``directory``."""
    token = FIT_CACHE.set(None if directory is None else Path(directory))
    try:
        yield
    finally:
        FIT_CACHE.reset(token)


def _fit_functions() -> dict[str, Any]:
    from vfix import geometry as g

    return {
        "curve": g.fit_curve,
        "surface": g.fit_surface,
        "plane": g.fit_plane,
        "sphere": g.fit_sphere,
        "cylinder": g.fit_cylinder,
    }


def read_points(path: str | Path, scale: float = 1.0) -> np.ndarray:
    """(N, 3) points [m] from a point file (times ``scale``); see the module notes.

    Raises:
        ConfigurationError: a missing or unreadable file, or not three columns.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigurationError(f"data file not found: {str(p)!r}", name="data", value=str(p))
    suffix = p.suffix.lower()
    try:
        if suffix == ".npy":
            P = np.load(p)
        elif suffix == ".npz":
            with np.load(p) as z:
                keys = list(z.keys())
                P = z["points"] if "points" in keys else z[keys[0]] if len(keys) == 1 else None
                if P is None:
                    raise ConfigurationError(f"{p.name}: no array 'points' among {keys}",
                                             name="data", value=str(p))  # fmt: skip
        else:
            text = p.read_text()
            delim = "," if "," in text.split("\n", 3)[-1] or suffix == ".csv" else None
            try:
                P = np.loadtxt(p, delimiter=delim, comments="#", ndmin=2)
            except ValueError:  # a header line
                P = np.loadtxt(p, delimiter=delim, comments="#", ndmin=2, skiprows=1)
    except (OSError, ValueError) as exc:
        raise ConfigurationError(f"cannot read {str(p)!r}: {exc}", name="data",
                                 value=str(p)) from exc  # fmt: skip
    P = np.asarray(P, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ConfigurationError(f"{p.name}: expected three columns x, y, z, got shape "
                                 f"{P.shape}", name="data", value=str(p))  # fmt: skip
    return P * float(scale)


def _mesh_points(path: Path, t: Table | None, scale: float, samples: int, seed: int) -> Any:
    from vfix.geometry.fitting.mesh import face_groups, load_mesh, region_faces, sample_faces

    mesh = load_mesh(path)
    if scale != 1.0:
        mesh.apply_scale(scale)
    sel: dict[str, Any] = {}
    if t is not None:
        box = t.matrix("box", 3, None)
        sel["box"] = box
        sel["seed"] = t.vector("seed", 3, None)
        sel["radius"] = t.float("radius", None, min=0.0, strict_min=True)
        group = t.int("group", -1, min=-1)
        angle = t.float("angle", 20.0, min=0.0, strict_min=True)
        t.finish()
        if group >= 0:
            groups = face_groups(mesh, angle)
            if group >= len(groups):
                raise t.error("group", f"the mesh has {len(groups)} face groups at {angle}°, "
                              f"got group = {group}", group)  # fmt: skip
            sel["faces"] = groups[group]
    faces = region_faces(mesh, **sel)
    return sample_faces(mesh, faces, samples, seed)[0]


def build_fit(t: Table, build_manifold: Callable[[Table], Any]) -> Any:
    """The manifold of a ``type = "fit"`` table (fitted now, or read from the cache).

    Args:
        t: the ``[[manifold]]`` table.
        build_manifold: builds the cached fit's own manifold table (a fitted type, never
            ``"fit"``): :func:`vfix.scenarios.factories.build_manifold`, which calls this.
    """
    fns = _fit_functions()
    kind = t.str("fit", choices=FIT_KINDS)
    data = Path(t.str("data"))
    if not data.is_absolute() and t.file not in (None, "<dict>"):
        data = Path(t.file).parent / data
    scale = t.float("scale", 1.0, min=0.0, strict_min=True)
    samples = t.int("samples", 5000, min=16)
    sample_seed = t.int("sample_seed", 0, min=0)
    use_cache = t.bool("cache", True)
    region_t = t.table("region", None) if "region" in t else None
    for key in _PATCH_KEYS:
        if key in t:
            t.raw(key)
    opts = {k: v for k, v in t.data.items() if k not in _OWN_KEYS and k not in _PATCH_KEYS}
    cache_dir = FIT_CACHE.get() if use_cache else None
    cached = None
    if cache_dir is not None and data.is_file():
        h = hashlib.sha256(data.read_bytes())
        spec = {k: t.data[k] for k in sorted(t.data) if k not in (*_PATCH_KEYS, "data")}
        h.update(json.dumps([spec, _VERSION], sort_keys=True, default=str).encode())
        cached = Path(cache_dir) / f"fit-{h.hexdigest()[:16]}.toml"
        if cached.is_file():
            with cached.open("rb") as fh:
                table = tomllib.load(fh)["manifold"][0]
            for key in opts:  # consumed by the cached fit
                t.raw(key)
            if region_t is not None:
                region_t._used.update(region_t.data)
            logger.info("fit of %s read from the cache %s", data, cached)
            return build_manifold(Table(table, str(cached), "manifold[0]"))
    try:
        if data.suffix.lower() in MESH_SUFFIXES:
            points = _mesh_points(data, region_t, scale, samples, sample_seed)
        else:
            if region_t is not None:
                raise t.error("region", "selects faces of a mesh; the data file is a point file")
            points = read_points(data, scale)
    except ScenarioError:
        raise
    except ConfigurationError as exc:
        raise ScenarioError(str(exc), file=t.file, key=t.key("data"), value=str(data)) from exc
    manifold = construct(fns[kind], t, skip=_OWN_KEYS + _PATCH_KEYS, extra={"points": points})
    logger.info("fitted %s to %s: %s", kind, data, manifold.fit_report.summary())
    if cached is not None:
        cached.parent.mkdir(parents=True, exist_ok=True)
        header = f"# {manifold.fit_report.summary()}\n# data: {data}\n"
        cached.write_text(header + to_toml(manifold_table(manifold)))
    return manifold


# --------------------------------------------------------------------------- tables, TOML
def manifold_table(m: Any) -> dict[str, Any]:
    """A scenario ``[[manifold]]`` table (dict) rebuilding ``m`` (the fitted kinds:
    PiecewiseCubicCurve, BSplineSurface, Plane, Sphere, Cylinder)."""
    from vfix import geometry as g

    def arr(x: Any) -> Any:
        return np.asarray(x, dtype=float).tolist()

    if isinstance(m, g.PiecewiseCubicCurve):
        t: dict[str, Any] = {"type": "piecewise_cubic", "knots": arr(m.knots),
                             "coef": arr(m.coef), "closed": bool(m.closed)}  # fmt: skip
    elif isinstance(m, g.BSplineSurface):
        t = {"type": "bspline", "control_points": arr(m.control_points), "domain": arr(m.domain)}
    elif isinstance(m, g.Plane):
        t = {"type": "plane", "point": arr(m.origin), "normal": arr(m.normal), "u_axis": arr(m.u)}
        if np.all(np.isfinite(m.domain)):
            t["bounds"] = arr(m.domain)
    elif isinstance(m, g.Sphere):
        t = {"type": "sphere", "center": arr(m.center), "radius": float(m.radius),
             "pole_axis": arr(m.pole_axis), "u_axis": arr(m.u)}  # fmt: skip
    elif isinstance(m, g.Cylinder):
        t = {"type": "cylinder", "point": arr(m.point), "axis": arr(m.axis),
             "radius": float(m.radius), "u_axis": arr(m.u)}  # fmt: skip
        if m.height is not None:
            t["height"] = float(m.height)
    else:
        raise ConfigurationError(f"no scenario table for {type(m).__name__}", name="manifold",
                                 value=m)  # fmt: skip
    o = getattr(m, "orientation", None)
    if o is not None and hasattr(o, "euler_zyx"):
        t["orientation"] = arr(o.euler_zyx)
    return t


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        inner = ", ".join(_toml_value(x) for x in v)
        return f"[{inner}]"
    raise ConfigurationError(f"cannot write {type(v).__name__} to TOML", name="value", value=v)


def to_toml(table: dict[str, Any], header: str = "[[manifold]]") -> str:
    """A flat table as TOML text (numbers, strings, booleans, nested lists of numbers)."""
    lines = [header] + [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"
