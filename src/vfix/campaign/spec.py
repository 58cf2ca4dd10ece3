"""The campaign specification: what is randomized or swept, and how one trial's draws are made.

A campaign is declared in a ``[campaign]`` table of the scenario file or in a separate campaign
file (a TOML file holding a ``[campaign]`` table, or those keys at its top level); the format
is documented in ``docs/campaigns.md``. :meth:`CampaignSpec.trial_document` turns the base
scenario document and a trial index k into the trial's scenario document: a deep copy with the
drawn values written in, and ``seed`` set to the trial's own seed. Every draw of trial k comes
from random generators seeded by ``(campaign seed, k, name of the draw)`` only
(:class:`numpy.random.SeedSequence`), so trial k's document, and hence its run, does not depend
on the other trials, on the number of workers or on the backend.

Distributions (any place a drawn value is allowed):

* a number, string or bool: that constant;
* ``[lo, hi]``: uniform on [lo, hi];
* a one-key table ``{uniform = [lo, hi]}``, ``{normal = [mean, std]}``,
  ``{loguniform = [lo, hi]}`` (lo > 0), ``{integers = [lo, hi]}`` (inclusive) or
  ``{choice = [v0, v1, ...]}``.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
import tomllib
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vfix.errors import ScenarioError

__all__ = ["CampaignSpec", "Distribution", "load_campaign_spec", "set_path", "trial_seed"]

_DIST_KINDS = ("uniform", "normal", "loguniform", "integers", "choice")

_TOP_KEYS = (
    "seed", "trials", "duration", "metric", "bound", "worst", "push", "hand", "sensor",
    "payload", "friction", "start", "parameters", "sweep",
)  # fmt: skip
_SECTION_KEYS = {
    "push": ("count", "magnitude", "direction", "start", "duration", "ramp"),
    "hand": ("waypoint_offset", "time_scale", "stiffness_scale", "force_noise_std"),
    "sensor": ("noise_std_force", "noise_std_torque", "bias_force", "bias_torque"),
    "payload": ("mass", "mismatch", "com"),
    "friction": ("scale",),
    "start": ("position", "orientation", "joints"),
    "sweep": ("mode", "points", "repeats", "parameters"),
}
_PUSH_DIRECTIONS = ("sphere", "horizontal", "down")


def trial_seed(campaign_seed: int, trial: int) -> int:
    """The scenario seed of trial ``trial`` (0 <= seed < 2³¹), from SeedSequence([seed, trial])."""
    state = np.random.SeedSequence([int(campaign_seed), int(trial)]).generate_state(1)
    return int(state[0] & 0x7FFFFFFF)


def _rng(campaign_seed: int, trial: int, name: str) -> np.random.Generator:
    """The generator of one named draw of one trial (independent of every other draw)."""
    return np.random.default_rng(
        np.random.SeedSequence([int(campaign_seed), int(trial), zlib.crc32(name.encode())])
    )


class Distribution:
    """One declared distribution (module docstring); ``draw(rng)`` returns a plain value.

    Args:
        spec: the declaration as read from TOML.
        where: its dotted key, for error messages.
        file: the campaign's file, for error messages.
    """

    def __init__(self, spec: Any, where: str, file: str) -> None:
        self.where = where
        self.file = file
        self.kind = "constant"
        self.args: Any = spec
        if isinstance(spec, list):
            self._set("uniform", spec)
        elif isinstance(spec, dict):
            if len(spec) != 1 or next(iter(spec)) not in _DIST_KINDS:
                raise self._error(
                    f"a distribution table has exactly one key of {list(_DIST_KINDS)}, got "
                    f"{sorted(spec)}",
                    spec,
                )
            kind, args = next(iter(spec.items()))
            self._set(kind, args)
        elif not isinstance(spec, int | float | str | bool):
            raise self._error(f"must be a number, [lo, hi] or a distribution table, got {spec!r}")

    def _error(self, message: str, value: Any = None) -> ScenarioError:
        return ScenarioError(message, file=self.file, key=self.where, value=value)

    def _set(self, kind: str, args: Any) -> None:
        if kind == "choice":
            if not isinstance(args, list) or not args:
                raise self._error(f"choice needs a non-empty list of values, got {args!r}", args)
        else:
            ok = (
                isinstance(args, list)
                and len(args) == 2
                and all(isinstance(x, int | float) and not isinstance(x, bool) for x in args)
                and all(math.isfinite(x) for x in args)
            )
            if not ok:
                raise self._error(f"{kind} needs two finite numbers [a, b], got {args!r}", args)
            a, b = float(args[0]), float(args[1])
            if kind in ("uniform", "loguniform", "integers") and not a <= b:
                raise self._error(f"{kind} needs lo <= hi, got {args!r}", args)
            if kind == "loguniform" and not a > 0.0:
                raise self._error(f"loguniform needs lo > 0, got {args!r}", args)
            if kind == "normal" and not b >= 0.0:
                raise self._error(f"normal needs std >= 0, got {args!r}", args)
        self.kind, self.args = kind, args

    def draw(self, rng: np.random.Generator) -> Any:
        """One value (float, int, or the constant / chosen value as given)."""
        k, a = self.kind, self.args
        if k == "constant":
            return a
        if k == "uniform":
            return float(rng.uniform(float(a[0]), float(a[1])))
        if k == "normal":
            return float(rng.normal(float(a[0]), float(a[1])))
        if k == "loguniform":
            return float(math.exp(rng.uniform(math.log(a[0]), math.log(a[1]))))
        if k == "integers":
            return int(rng.integers(int(a[0]), int(a[1]), endpoint=True))
        return copy.deepcopy(a[int(rng.integers(len(a)))])


_PATH_PART = re.compile(r"^([^\[\]]+)((?:\[\d+\])*)$")


def _path_parts(path: str) -> list[str | int]:
    parts: list[str | int] = []
    for piece in path.split("."):
        m = _PATH_PART.match(piece)
        if not m:
            raise ScenarioError(
                f"bad parameter path {path!r}: use dotted keys with optional [i] indices, "
                "e.g. 'region.impedance.normal.k' or 'operator[0].stiffness'",
                key=path,
            )
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return parts


def set_path(doc: dict[str, Any], path: str, value: Any) -> None:
    """Set ``doc[a][b][i]... = value`` for a dotted path ``"a.b[i]..."`` (tables are created).

    Raises:
        ScenarioError: an index out of range or a path through a non-table value.
    """
    parts = _path_parts(path)
    node: Any = doc
    for j, part in enumerate(parts[:-1]):
        nxt = parts[j + 1]
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                raise ScenarioError(f"index [{part}] out of range in {path!r}", key=path)
            node = node[part]
            continue
        if not isinstance(node, dict):
            raise ScenarioError(f"{part!r} in {path!r} is not inside a table", key=path)
        if part not in node:
            node[part] = [] if isinstance(nxt, int) else {}
        node = node[part]
    last = parts[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise ScenarioError(f"index [{last}] out of range in {path!r}", key=path)
        node[last] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ScenarioError(f"{last!r} in {path!r} is not inside a table", key=path)


def _plain(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


@dataclass
class CampaignSpec:
    """A parsed ``[campaign]`` table (see ``docs/campaigns.md``).

    Attributes:
        data: the table as parsed.
        file: where it came from (for messages).
        seed: campaign seed (trial seeds derive from it, :func:`trial_seed`).
        trials: default number of trials (``--trials`` overrides).
        duration: simulated duration per trial [s] (None: the scenario's).
        metric: the headline figure: a key of ``metrics.json`` (dotted for nested, e.g.
            ``"headline.penetration_max"``); None: chosen by the scenario's kind.
        bound: the fixture's bound on the metric (None: from the scenario's targets if any).
        worst: how many worst trials are written out as scenario files.
        sweep: the ``sweep`` table or None.
    """

    data: dict[str, Any]
    file: str = "<campaign>"
    seed: int = 0
    trials: int = 100
    duration: float | None = None
    metric: str | None = None
    bound: float | None = None
    worst: int = 5
    sweep: dict[str, Any] | None = None
    _dists: dict[str, Distribution] = field(default_factory=dict, repr=False)
    _points: list[dict[str, Any]] | None = field(default=None, repr=False)

    @classmethod
    def from_table(cls, data: dict[str, Any], file: str = "<campaign>") -> CampaignSpec:
        """Validate a ``[campaign]`` table (unknown keys are errors naming the key)."""
        if not isinstance(data, dict):
            raise ScenarioError(f"must be a table, got {data!r}", file=file, key="campaign")
        _check_keys(data, _TOP_KEYS, "campaign", file)
        for sec, keys in _SECTION_KEYS.items():
            if sec in data:
                if not isinstance(data[sec], dict):
                    raise ScenarioError(
                        f"must be a table, got {data[sec]!r}", file=file, key=f"campaign.{sec}"
                    )
                _check_keys(data[sec], keys, f"campaign.{sec}", file)

        def number(key: str, default: Any, kind: type, lo: float) -> Any:
            v = data.get(key, default)
            if v is None:
                return None
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ScenarioError(
                    f"must be a number, got {v!r}", file=file, key=f"campaign.{key}"
                )
            if kind is int and not isinstance(v, int):
                raise ScenarioError(
                    f"must be an integer, got {v!r}", file=file, key=f"campaign.{key}"
                )
            if v < lo:
                raise ScenarioError(f"must be >= {lo}, got {v!r}", file=file, key=f"campaign.{key}")
            return kind(v)

        spec = cls(
            data=data,
            file=file,
            seed=number("seed", 0, int, 0),
            trials=number("trials", 100, int, 1),
            duration=number("duration", None, float, 1e-9),
            metric=data.get("metric"),
            bound=number("bound", None, float, 0.0),
            worst=number("worst", 5, int, 0),
            sweep=data.get("sweep"),
        )
        if spec.metric is not None and not isinstance(spec.metric, str):
            raise ScenarioError(
                f"must be a metric name (string), got {spec.metric!r}",
                file=file,
                key="campaign.metric",
            )
        spec._compile()
        return spec

    # ----------------------------------------------------------------------- validation
    def _dist(self, where: str, value: Any) -> Distribution:
        d = Distribution(value, f"campaign.{where}", self.file)
        self._dists[where] = d
        return d

    def _compile(self) -> None:
        for sec in ("push", "hand", "sensor", "payload", "friction", "start"):
            for key, value in self.data.get(sec, {}).items():
                if sec == "push" and key == "direction":
                    ok = (isinstance(value, str) and value in _PUSH_DIRECTIONS) or (
                        isinstance(value, list) and len(value) == 3
                    )
                    if not ok:
                        raise ScenarioError(
                            f"must be one of {list(_PUSH_DIRECTIONS)} or a fixed world vector "
                            f"[x, y, z], got {value!r}",
                            file=self.file,
                            key="campaign.push.direction",
                        )
                    continue
                if sec == "payload" and key == "com":
                    continue
                self._dist(f"{sec}.{key}", value)
        params = self.data.get("parameters", {})
        if not isinstance(params, dict):
            raise ScenarioError(
                f"must be a table of 'dotted.path' = distribution, got {params!r}",
                file=self.file,
                key="campaign.parameters",
            )
        for path, value in params.items():
            _path_parts(path)
            self._dist(f"parameters.{path}", value)
        if self.sweep is not None:
            self._points = self._sweep_points()

    def _sweep_points(self) -> list[dict[str, Any]]:
        sw = self.sweep or {}
        mode = sw.get("mode", "grid")
        if mode not in ("grid", "random"):
            raise ScenarioError(
                f"must be 'grid' or 'random', got {mode!r}",
                file=self.file,
                key="campaign.sweep.mode",
            )
        params = sw.get("parameters", {})
        if not isinstance(params, dict) or not params:
            raise ScenarioError(
                "needs at least one 'dotted.path' = values entry",
                file=self.file,
                key="campaign.sweep.parameters",
            )
        names = list(params)
        for n in names:
            _path_parts(n)
        if mode == "grid":
            for n in names:
                if not isinstance(params[n], list) or not params[n]:
                    raise ScenarioError(
                        f"a grid sweep needs a non-empty list of values, got {params[n]!r}",
                        file=self.file,
                        key=f"campaign.sweep.parameters.{n}",
                    )
            return [
                dict(zip(names, combo, strict=True))
                for combo in itertools.product(*(params[n] for n in names))
            ]
        count = sw.get("points", 10)
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ScenarioError(
                f"must be an integer >= 1, got {count!r}",
                file=self.file,
                key="campaign.sweep.points",
            )
        dists = {
            n: Distribution(params[n], f"campaign.sweep.parameters.{n}", self.file) for n in names
        }
        return [
            {n: dists[n].draw(_rng(self.seed, -1 - i, f"sweep.{n}")) for n in names}
            for i in range(count)
        ]

    # ----------------------------------------------------------------------- sweep points
    @property
    def repeats(self) -> int:
        """Trials per sweep point (``sweep.repeats``, default 1)."""
        r = (self.sweep or {}).get("repeats", 1)
        if isinstance(r, bool) or not isinstance(r, int) or r < 1:
            raise ScenarioError(
                f"must be an integer >= 1, got {r!r}", file=self.file, key="campaign.sweep.repeats"
            )
        return r

    @property
    def points(self) -> list[dict[str, Any]]:
        """The sweep points (a list of {path: value}); [] without a sweep."""
        return list(self._points or [])

    def default_trials(self) -> int:
        """Points × repeats for a sweep, else ``trials``."""
        return len(self._points) * self.repeats if self._points else self.trials

    def point_of(self, trial: int) -> int | None:
        """The sweep point index of a trial (None without a sweep)."""
        if not self._points:
            return None
        return (int(trial) // self.repeats) % len(self._points)

    # ----------------------------------------------------------------------- one trial
    def trial_document(
        self, base: dict[str, Any], trial: int, *, robot_friction: Any = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """The scenario document of trial ``trial`` and the flat dict of its drawn values.

        Args:
            base: the parsed base scenario (its ``campaign`` table is dropped).
            trial: trial index k >= 0.
            robot_friction: ``(viscous (6,), coulomb (6,))`` of the controller's robot model,
                needed for ``friction.scale`` when the scenario's ``[plant]`` does not set
                ``viscous``/``coulomb`` itself.

        Returns:
            ``(document, drawn)``: the trial's scenario (with ``seed`` = :func:`trial_seed`)
            and {name: value} of every drawn value (vectors as lists).
        """
        doc = copy.deepcopy({k: v for k, v in base.items() if k != "campaign"})
        drawn: dict[str, Any] = {}
        seed = trial_seed(self.seed, trial)
        doc["seed"] = seed
        if self.duration is not None:
            doc["duration"] = float(self.duration)

        def draw(name: str) -> Any:
            d = self._dists[name]
            return d.draw(_rng(self.seed, trial, name))

        data = self.data
        plant = doc.setdefault("plant", {})
        robot = doc.setdefault("robot", {})
        if "friction" in data and "scale" in data["friction"]:
            s = float(draw("friction.scale"))
            drawn["friction.scale"] = s
            for key, idx in (("viscous", 0), ("coulomb", 1)):
                cur = plant.get(key)
                if cur is None:
                    if robot_friction is None:
                        raise ScenarioError(
                            "friction.scale needs the model's friction (pass robot_friction) or "
                            f"explicit plant.{key}",
                            file=self.file,
                            key="campaign.friction.scale",
                        )
                    cur = robot_friction[idx]
                arr = np.broadcast_to(np.asarray(cur, dtype=float), (6,)) * s
                plant[key] = [float(x) for x in arr]
        if "sensor" in data:
            sensor = plant.setdefault("sensor", {})
            sec = data["sensor"]
            for key in ("noise_std_force", "noise_std_torque"):
                if key in sec:
                    v = abs(float(draw(f"sensor.{key}")))
                    sensor[key] = v
                    drawn[f"sensor.{key}"] = v
            if "bias_force" in sec or "bias_torque" in sec:
                bias = [float(x) for x in sensor.get("bias", [0.0] * 6)]
                for key, sl in (("bias_force", slice(0, 3)), ("bias_torque", slice(3, 6))):
                    if key not in sec:
                        continue
                    d = self._dists[f"sensor.{key}"]
                    rng = _rng(self.seed, trial, f"sensor.{key}")
                    vals = []
                    for _ in range(3):
                        if d.kind == "constant":  # a symmetric bound b: uniform on [-b, b]
                            b = abs(float(d.args))
                            vals.append(float(rng.uniform(-b, b)))
                        else:
                            vals.append(float(d.draw(rng)))
                    bias[sl] = vals
                    drawn[f"sensor.{key}"] = vals
                sensor["bias"] = bias
        if "payload" in data:
            sec = data["payload"]
            mass = (
                float(draw("payload.mass"))
                if "mass" in sec
                else float(plant.get("payload_mass", 0.0))
            )
            mass = max(mass, 0.0)
            plant["payload_mass"] = mass
            drawn["payload.mass"] = mass
            if "com" in sec:
                plant["payload_com"] = [float(x) for x in sec["com"]]
                robot["model_payload_com"] = [float(x) for x in sec["com"]]
            if "mismatch" in sec:
                d = self._dists["payload.mismatch"]
                rng = _rng(self.seed, trial, "payload.mismatch")
                if d.kind == "constant":  # ±m: relative model error uniform on [-m, m]
                    e = float(rng.uniform(-abs(float(d.args)), abs(float(d.args))))
                else:
                    e = float(d.draw(rng))
                robot["model_payload_mass"] = max(mass * (1.0 + e), 0.0)
                drawn["payload.mismatch"] = e
        if "start" in data:
            self._start(doc, trial, drawn)
        if "hand" in data:
            self._hand(doc, trial, drawn, draw)
        if "push" in data:
            self._push(doc, trial, drawn, draw)
        for name in self._dists:
            if name.startswith("parameters."):
                path = name[len("parameters.") :]
                v = _plain(draw(name))
                set_path(doc, path, v)
                drawn[path] = v
        point = self.point_of(trial)
        if point is not None:
            drawn["sweep_point"] = point
            for path, v in self.points[point].items():
                set_path(doc, path, copy.deepcopy(v))
                drawn[path] = v
        return doc, drawn

    def _start(self, doc: dict[str, Any], trial: int, drawn: dict[str, Any]) -> None:
        sec = self.data["start"]
        robot = doc["robot"]
        for key, target in (
            ("position", "start_position"),
            ("orientation", "start_orientation"),
            ("joints", "q0"),
        ):
            if key not in sec:
                continue
            if target not in robot:
                raise ScenarioError(
                    f"perturbs robot.{target}, which the scenario does not set",
                    file=self.file,
                    key=f"campaign.start.{key}",
                )
            d = self._dists[f"start.{key}"]
            rng = _rng(self.seed, trial, f"start.{key}")
            base = [float(x) for x in robot[target]]
            delta = []
            for _ in base:
                if d.kind == "constant":  # a symmetric bound b per component
                    b = abs(float(d.args))
                    delta.append(float(rng.uniform(-b, b)))
                else:
                    delta.append(float(d.draw(rng)))
            robot[target] = [b + x for b, x in zip(base, delta, strict=True)]
            drawn[f"start.{key}"] = delta

    def _hand(self, doc: dict[str, Any], trial: int, drawn: dict[str, Any], draw: Any) -> None:
        sec = self.data["hand"]
        hands = [op for op in doc.get("operator", []) if op.get("type") == "hand"]
        if not hands:
            raise ScenarioError(
                "randomizes the hand, but the scenario has no [[operator]] of type 'hand'",
                file=self.file,
                key="campaign.hand",
            )
        for i, op in enumerate(hands):
            tag = f"hand[{i}]"
            target = op.get("target")
            if "time_scale" in sec:
                s = float(draw("hand.time_scale"))
                if not s > 0.0:
                    raise ScenarioError(
                        f"drew a non-positive time scale {s}", file=self.file, key="campaign.hand"
                    )
                if isinstance(target, dict):
                    for key in ("durations", "duration"):
                        if key in target:
                            v = target[key]
                            target[key] = (
                                [float(x) * s for x in v] if isinstance(v, list) else float(v) * s
                            )
                    if "start_time" in target:
                        target["start_time"] = float(target["start_time"]) * s
                drawn[f"{tag}.time_scale"] = s
            if "waypoint_offset" in sec and isinstance(target, dict) and "points" in target:
                d = self._dists["hand.waypoint_offset"]
                rng = _rng(self.seed, trial, f"{tag}.waypoint_offset")
                pts = [[float(x) for x in p] for p in target["points"]]
                # the first waypoint is the start pose: it stays
                offsets = []
                for p in pts[1:]:
                    for j in range(3):
                        if d.kind == "constant":  # a symmetric bound b per component
                            b = abs(float(d.args))
                            dx = float(rng.uniform(-b, b))
                        else:
                            dx = float(d.draw(rng))
                        p[j] += dx
                        offsets.append(abs(dx))
                target["points"] = pts
                drawn[f"{tag}.waypoint_offset_max"] = max(offsets, default=0.0)
            if "stiffness_scale" in sec:
                s = float(draw("hand.stiffness_scale"))
                for key in ("stiffness", "damping"):
                    if key in op:
                        v = op[key]
                        op[key] = [float(x) * s for x in v] if isinstance(v, list) else float(v) * s
                drawn[f"{tag}.stiffness_scale"] = s
            if "force_noise_std" in sec:
                v = abs(float(draw("hand.force_noise_std")))
                op["force_noise_std"] = v
                drawn[f"{tag}.force_noise_std"] = v

    def _push(self, doc: dict[str, Any], trial: int, drawn: dict[str, Any], draw: Any) -> None:
        sec = self.data["push"]
        count = int(draw("push.count")) if "count" in sec else 1
        duration_total = float(doc.get("duration", 0.0))
        ops = doc.setdefault("operator", [])
        if isinstance(ops, dict):
            ops = doc["operator"] = [ops]
        for i in range(max(count, 0)):
            tag = f"push[{i}]"

            def one(key: str, default: float, tag: str = tag) -> float:
                if key not in sec:
                    return default
                return float(
                    self._dists[f"push.{key}"].draw(_rng(self.seed, trial, f"{tag}.{key}"))
                )

            magnitude = one("magnitude", 50.0)
            dur = max(one("duration", 0.5), 1e-3)
            ramp = min(max(one("ramp", min(0.05, dur / 4)), 0.0), dur / 2)
            start = one(
                "start", float(_uniform01(self.seed, trial, tag)) * max(duration_total - dur, 0.0)
            )
            direction = sec.get("direction", "sphere")
            if isinstance(direction, list):
                dvec = [float(x) for x in direction]
            else:
                rng = _rng(self.seed, trial, f"{tag}.direction")
                v = rng.normal(size=3)
                if direction == "horizontal":
                    v[2] = 0.0
                elif direction == "down":
                    v[2] = -abs(v[2]) - 1e-9
                n = float(np.linalg.norm(v))
                dvec = [float(x) for x in (v / n if n > 0 else np.array([0.0, 0.0, -1.0]))]
            ops.append(
                {
                    "type": "push",
                    "start": start,
                    "duration": dur,
                    "direction": dvec,
                    "magnitude": magnitude,
                    "ramp": ramp,
                }
            )
            drawn[f"{tag}.magnitude"] = magnitude
            drawn[f"{tag}.start"] = start
            drawn[f"{tag}.duration"] = dur
            drawn[f"{tag}.direction"] = dvec
        drawn["push.count"] = count


def _uniform01(seed: int, trial: int, tag: str) -> float:
    return float(_rng(seed, trial, f"{tag}.start").uniform())


def _check_keys(table: dict[str, Any], allowed: tuple[str, ...], where: str, file: str) -> None:
    import difflib

    for k in table:
        if k not in allowed:
            hint = difflib.get_close_matches(k, list(allowed), n=1)
            more = f" (did you mean {hint[0]!r}?)" if hint else ""
            raise ScenarioError(
                f"unknown key{more}; allowed: {list(allowed)}", file=file, key=f"{where}.{k}"
            )


def load_campaign_spec(
    scenario_data: dict[str, Any], scenario_file: str, campaign_file: str | Path | None = None
) -> CampaignSpec:
    """The campaign of a scenario: from ``campaign_file`` if given, else its ``[campaign]`` table.

    A campaign file holds a ``[campaign]`` table or the campaign keys at its top level.

    Raises:
        ScenarioError: no campaign declared, unreadable file, or a bad key/value.
    """
    if campaign_file is not None:
        path = Path(campaign_file)
        if not path.is_file():
            raise ScenarioError("campaign file not found", file=str(path))
        try:
            with path.open("rb") as fh:
                data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"not valid TOML: {exc}", file=str(path)) from exc
        table = data.get("campaign", data)
        return CampaignSpec.from_table(table, str(path))
    table = scenario_data.get("campaign")
    if table is None:
        return CampaignSpec.from_table({}, scenario_file)
    return CampaignSpec.from_table(table, scenario_file)
