"""Seeded mutations of scenario documents, shared by the fuzz test and its report script.

:func:`mutants` yields ``(label, document)`` pairs: the built-in scenario with one or two
random leaf mutations (type changes, extreme values, deletions, unknown keys), plus targeted
mutations that once made plausible-looking files run away or crash (issue 11).
:func:`dumps` writes a document as TOML (inline tables, so any structure round-trips).
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import random
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Outcome", "dumps", "mutants", "run_case"]


class _Deep:
    """A ``depth``-deep nested one-element array (written without recursion)."""

    def __init__(self, depth: int) -> None:
        self.depth = depth

    def __repr__(self) -> str:
        return f"<{self.depth}-deep array>"


def _value(v: Any) -> str:
    if isinstance(v, _Deep):
        return "[" * v.depth + "1.0" + "]" * v.depth
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} as TOML")


def dumps(doc: dict[str, Any]) -> str:
    """The document as TOML (one ``key = value`` line per top-level key)."""
    return "".join(f"{json.dumps(k)} = {_value(v)}\n" for k, v in doc.items())


def _leaves(node: Any, path: tuple = ()) -> Iterator[tuple]:
    """Paths of every value that is not a table / array of tables."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(node, list) and node and all(isinstance(x, dict) for x in node):
        for i, v in enumerate(node):
            yield from _leaves(v, (*path, i))
    else:
        yield path


def _get(doc: Any, path: tuple) -> Any:
    for p in path:
        doc = doc[p]
    return doc


def _set(doc: Any, path: tuple, value: Any) -> None:
    _get(doc, path[:-1])[path[-1]] = value


def _nested(depth: int) -> Any:
    return _Deep(depth)


def _mutate_value(v: Any, rng: random.Random) -> Any:
    if isinstance(v, bool):
        return rng.choice(["false", "true", 0, 1, not v, [v]])
    if isinstance(v, int | float):
        f = float(v)
        return rng.choice(
            [0, 0.0, -f, f * 1e9, f * 1e-9, 1e300, -1e300, math.nan, math.inf, str(v), True,
             [v], f * 10.0, f + 0.3, 1000000, -1, f * 1.7, 1e-12]
        )  # fmt: skip
    if isinstance(v, str):
        return rng.choice(["", "quantum", "x" * 200_000, 5, v.upper(), [v], v + " "])
    if isinstance(v, list):
        flat = [x for x in v if isinstance(x, int | float) and not isinstance(x, bool)]
        return rng.choice(
            [[], [x * 100.0 for x in flat] or [1e9], [*v, 0.0], v[:-1], _nested(5000),
             [str(x) for x in v], [math.nan, *v[1:]], 3.0, [[x] for x in v], [1e300] * len(v)]
        )  # fmt: skip
    return None


def _random_mutant(doc: dict, rng: random.Random) -> tuple[str, dict]:
    d = copy.deepcopy(doc)
    labels = []
    for _ in range(rng.choice((1, 1, 1, 2))):
        leaves = [p for p in _leaves(d) if p and p[0] not in ("description",)]
        path = rng.choice(leaves)
        what = rng.random()
        key = ".".join(str(p) for p in path)
        if what < 0.08:
            del _get(d, path[:-1])[path[-1]]
            labels.append(f"del {key}")
        elif what < 0.14:
            _get(d, path[:-1])["frobnicate"] = 1.0
            labels.append(f"unknown key next to {key}")
        else:
            new = _mutate_value(_get(d, path), rng)
            _set(d, path, new)
            text = repr(new)
            labels.append(f"{key} = {text[:40]}{'...' if len(text) > 40 else ''}")
    return "; ".join(labels), d


def _first(doc: dict, name: str) -> dict | None:
    v = doc.get(name)
    if isinstance(v, list):
        return v[0] if v else None
    return v


def _targeted(doc: dict) -> Iterator[tuple[str, dict]]:
    """The mutations of issue 11's list that apply to ``doc``."""

    def variant(label: str, fn: Any) -> tuple[str, dict] | None:
        d = copy.deepcopy(doc)
        if fn(d) is False:
            return None
        return label, d

    def plant(d: dict) -> dict:
        return d.setdefault("plant", {})

    def sensor(d: dict) -> dict:
        return plant(d).setdefault("sensor", {})

    def fixture(d: dict) -> dict | bool:
        return d.get("fixture", False)

    def man(d: dict) -> dict:
        return d["manifold"][0]

    edits: list[tuple[str, Any]] = [
        ("plant.friction = false", lambda d: plant(d).__setitem__("friction", False)),
        ('plant.friction = "false"', lambda d: plant(d).__setitem__("friction", "false")),
        ("plant.torque_limits = 1e-9", lambda d: plant(d).__setitem__("torque_limits", 1e-9)),
        ("plant.substeps = 1000000", lambda d: plant(d).__setitem__("substeps", 1000000)),
        ('plant.dt = "0.001"', lambda d: plant(d).__setitem__("dt", "0.001")),
        ("plant.dt = 1e-9", lambda d: plant(d).__setitem__("dt", 1e-9)),
        ("duration = 1e5", lambda d: d.__setitem__("duration", 1e5)),
        ("sensor.noise_std_force = 1e9", lambda d: sensor(d).__setitem__("noise_std_force", 1e9)),
        ("sensor.seed = -1", lambda d: sensor(d).__setitem__("seed", -1)),
        ('sensor.faults = "nan"', lambda d: sensor(d).__setitem__("faults", "nan")),
        ("sensor.faults = [{}]", lambda d: sensor(d).__setitem__("faults", [{}])),
        ("title = 200000 chars", lambda d: d.__setitem__("title", "t" * 200_000)),
        ("q0 and start_position", lambda d: d["robot"].__setitem__("q0", [0.0] * 6)),
        ("robot.tcp_frame = 'flange'", lambda d: d["robot"].__setitem__("tcp_frame", "flange")),
        ("robot.model_payload_mass = 1000", lambda d: d["robot"].__setitem__(
            "model_payload_mass", 1000.0)),
        ("robot.start_position 0.3 m off", lambda d: "start_position" in d["robot"] and d[
            "robot"].__setitem__("start_position", [
                x + (0.3 if i == 2 else 0.0) for i, x in enumerate(d["robot"]["start_position"])
            ])),
        ("seed = -1", lambda d: d.__setitem__("seed", -1)),
        ("5000-deep array", lambda d: man(d).__setitem__("orientation", _nested(5000))),
        ("fixture.law = quantum", lambda d: fixture(d) and fixture(d).__setitem__(
            "law", "quantum")),
        ("fixture.gains 1e9", lambda d: fixture(d) and fixture(d).__setitem__(
            "gains", {"a_xi": [1e9, 1e9], "a_eta": [1e9, 1e9], "a_o": [1e9, 1e9]}
            if fixture(d).get("law", "dynamic") == "dynamic" else {"preset": "table6"})),
        ("fixture.gains.a_o = 3", lambda d: fixture(d) and fixture(d).get(
            "law", "dynamic") == "dynamic" and fixture(d).__setitem__("gains", {"a_o": 3})),
        ("fixture.normal_stiffness = 0", lambda d: fixture(d) and fixture(d).__setitem__(
            "impedance", {"normal": {"k": 0.0}})),
        ('fixture.normal_stiffness = "x"', lambda d: fixture(d) and fixture(d).__setitem__(
            "impedance", {"normal": {"k": "x"}})),
        ("circle 10 m away r 100", lambda d: man(d).get("type") == "circle" and man(d).update(
            center=[10.0, 0.0, 0.9], radius=100.0)),
        ("normal = [0,0,1e300]", lambda d: "normal" in man(d) and isinstance(
            man(d)["normal"], list) and man(d).__setitem__("normal", [0.0, 0.0, 1e300])),
        ("deviation through the centre", lambda d: fixture(d) and man(d).get(
            "type") == "circle" and fixture(d).__setitem__(
            "deviation", {"type": "sinusoid", "amplitude": [0.2, 0.0], "frequency": 0.5})),
        ('closed = "false"', lambda d: man(d).get("type") == "spline" and man(d).__setitem__(
            "closed", "false")),
        ("subdivisions = 1e7", lambda d: man(d).get("type") == "spline" and man(d).__setitem__(
            "subdivisions", 10_000_000)),
        ("feasible_side = 1.7", lambda d: "feasible_side" in man(d) and man(d).__setitem__(
            "feasible_side", 1.7)),
        ("paraboloid a = 1e12", lambda d: man(d).get("type") == "paraboloid" and man(
            d).__setitem__("a", 1e12)),
        ("plant.gravity x10", lambda d: plant(d).__setitem__("gravity", [0.0, 0.0, -98.1])),
        ("plant.payload_mass = 1000", lambda d: plant(d).__setitem__("payload_mass", 1000.0)),
        ('integrator = ["euler"]', lambda d: plant(d).__setitem__("integrator", ["euler"])),
    ]  # fmt: skip
    for label, fn in edits:
        v = variant(label, fn)
        if v is not None:
            yield v


def mutants(doc: dict, seed: int, n_random: int) -> Iterator[tuple[str, dict]]:
    """The targeted mutations of ``doc`` and ``n_random`` seeded random ones."""
    yield from _targeted(doc)
    rng = random.Random(seed)
    for _ in range(n_random):
        yield _random_mutant(doc, rng)


@dataclass
class Outcome:
    """What ``vfix run`` did with one mutant: exit code, stderr's last line, peak TCP speed of
    the log (if one was written), status in metrics.json, wall time, and a traceback if an
    exception escaped ``main()``."""

    label: str
    code: int | None
    message: str
    status: str | None
    peak_speed: float
    finite: bool
    wall: float
    traceback: str = ""


def run_case(label: str, doc: dict, workdir: Path, duration: float = 0.2) -> Outcome:
    """Write ``doc`` to ``workdir/<i>.toml``, run ``vfix run`` in-process on it."""
    from vfix.cli.main import main
    from vfix.sim.log import SimLog

    workdir.mkdir(parents=True, exist_ok=True)
    i = len(list(workdir.glob("*.toml")))
    f = workdir / f"case{i}.toml"
    f.write_text(dumps(doc), encoding="utf-8")
    out = workdir / f"out{i}"
    err = io.StringIO()
    t0 = time.perf_counter()
    tb = ""
    code: int | None = None
    args = ["run", str(f), "--out", str(out), "--duration", str(duration), "--quiet",
            "--no-figures"]  # fmt: skip
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(args)
        except Exception:
            tb = traceback.format_exc()
    wall = time.perf_counter() - t0
    lines = [ln for ln in err.getvalue().splitlines() if ln.startswith("vfix:")]
    status, peak, finite = None, math.nan, True
    if (out / "metrics.json").is_file():
        status = json.loads((out / "metrics.json").read_text()).get("status")
        log = SimLog.load(out)
        v = np.linalg.norm(log.v_tcp, axis=1)
        finite = bool(np.all(np.isfinite(log.q)) and np.all(np.isfinite(log.v_tcp)))
        peak = float(v.max()) if v.size else 0.0
    return Outcome(label, code, lines[-1] if lines else "", status, peak, finite, wall, tb)
