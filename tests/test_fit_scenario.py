"""``type = "fit"`` scenario manifolds (fitted at build time, cached) and ``vfix fit``."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from vfix.cli.main import main
from vfix.errors import ScenarioError
from vfix.geometry import BSplineSurface, PiecewiseCubicCurve
from vfix.scenarios import load_scenario
from vfix.scenarios.factories import build_manifold
from vfix.scenarios.fit import fit_cache
from vfix.scenarios.reader import Table

SIGMA_R = [0.0, 0.7853981633974483, 3.041592653589793]

SCENARIO = """
name = "fit-seam"
kind = "guidance"
duration = 0.3

[robot]
start_position = [{x0}, {y0}, {z0}]
start_orientation = [0.0, 0.7853981633974483, 3.041592653589793]

[plant]
dt = 0.001

[[manifold]]
{manifold}
orientation = [0.0, 0.7853981633974483, 3.041592653589793]

[fixture]
level = "hard"
law = "kinematic"

[[operator]]
type = "push"
start = 0.05
duration = 0.2
direction = "tangent"
frame = "manifold"
magnitude = 10.0
ramp = 0.1
"""


def _seam(rng: np.random.Generator, n: int = 400) -> tuple[np.ndarray, np.ndarray]:
    s = np.linspace(0.0, 1.0, n)
    truth = np.column_stack([0.75 + 0.2 * s, -0.1 + 0.2 * s, 0.9 + 0.03 * np.sin(4 * s)])
    return truth, truth + rng.normal(0.0, 1e-4, truth.shape)


def _write_scenario(tmp_path, manifold: str, start) -> str:
    text = SCENARIO.format(manifold=manifold, x0=start[0], y0=start[1], z0=start[2])
    p = tmp_path / "fit-seam.toml"
    p.write_text(text)
    return str(p)


def test_fit_manifold_is_fitted_at_build_and_cached_next_to_the_output(tmp_path, monkeypatch):
    truth, P = _seam(np.random.default_rng(0))
    np.savetxt(tmp_path / "seam.csv", 1e3 * P, delimiter=",", header="x,y,z [mm]")
    path = _write_scenario(
        tmp_path, 'type = "fit"\ndata = "seam.csv"\nfit = "curve"\nscale = 1e-3', truth[0]
    )
    cache = tmp_path / "out" / "fits"
    with fit_cache(cache):
        built = load_scenario(path).build()
    (curve,) = built.manifolds
    assert isinstance(curve, PiecewiseCubicCurve)
    d = [curve.closest_point(y).distance for y in truth[5:-5:10]]
    assert np.sqrt(np.mean(np.square(d))) < 5e-5
    (cached,) = cache.glob("fit-*.toml")
    # the second build reads the cache: no fit runs
    import vfix.geometry.fitting.curve_fit as cf

    monkeypatch.setattr(cf, "fit_curve", lambda *a, **k: pytest.fail("refitted"))
    with fit_cache(cache):
        again = load_scenario(path).build().manifolds[0]
    th = np.linspace(*curve.domain[0], 50)
    assert np.allclose([again.point_at(t) for t in th], [curve.point_at(t) for t in th])
    assert list(cache.glob("fit-*.toml")) == [cached]


def test_vfix_run_of_a_fitted_seam_keeps_the_tcp_on_the_fit(tmp_path):
    truth, P = _seam(np.random.default_rng(1))
    np.save(tmp_path / "seam.npy", P)
    path = _write_scenario(tmp_path, 'type = "fit"\ndata = "seam.npy"\nfit = "curve"', truth[40])
    out = tmp_path / "out" / "run"
    assert main(["run", path, "--out", str(out), "--no-figures", "--quiet"]) == 0
    assert list((tmp_path / "out" / "fits").glob("fit-*.toml"))
    log = np.load(out / "log.npz")
    with fit_cache(tmp_path / "out" / "fits"):
        curve = load_scenario(path).build().manifolds[0]
    p = log["p_tcp"]
    dist = [curve.closest_point(y).distance for y in p[::10]]
    # the start pose is a point of the true seam, up to ~0.1 mm off the fit: pulled onto it
    assert np.linalg.norm(p[-1] - p[0]) > 2e-3 and max(dist) < 2e-4 and np.median(dist) < 5e-5


def test_fit_table_errors_name_the_key(tmp_path):
    _, P = _seam(np.random.default_rng(2))
    np.savetxt(tmp_path / "seam.txt", P)
    base = {"type": "fit", "data": str(tmp_path / "seam.txt"), "fit": "curve"}
    with pytest.raises(ScenarioError, match=r"\[m\.smoothng\].*did you mean 'smoothing'"):
        build_manifold(Table({**base, "smoothng": 1e-4}, "f.toml", "m"))
    with pytest.raises(ScenarioError, match=r"\[m\.fit\] must be one of"):
        build_manifold(Table({**base, "fit": "spline"}, "f.toml", "m"))
    with pytest.raises(ScenarioError, match="data file not found"):
        build_manifold(Table({**base, "data": "nope.csv"}, str(tmp_path / "f.toml"), "m"))
    with pytest.raises(ScenarioError, match="unordered"):
        Q = np.random.default_rng(0).permutation(P)
        np.savetxt(tmp_path / "shuffled.txt", Q)
        build_manifold(Table({**base, "data": str(tmp_path / "shuffled.txt")}, "f.toml", "m"))


def test_vfix_fit_writes_a_manifold_table_that_rebuilds_the_fit_and_a_plot(tmp_path, capsys):
    rng = np.random.default_rng(3)
    a, b = rng.random(3000), rng.random(3000)
    x, y = 0.2 * a - 0.1, 0.2 * b - 0.1
    P = np.column_stack([0.85 + x, y, 0.8 + (x**2 - y**2) / 0.6]) + rng.normal(0, 1e-4, (3000, 3))
    np.savez(tmp_path / "scan.npz", points=P)
    out = tmp_path / "patch.toml"
    assert main(["fit", str(tmp_path / "scan.npz"), "--out", str(out)]) == 0
    assert "bicubic B-spline: 3000 points" in capsys.readouterr().out
    png = out.with_suffix(".png")
    assert png.stat().st_size > 10_000
    with out.open("rb") as fh:
        (table,) = tomllib.load(fh)["manifold"]
    s = build_manifold(Table(table, str(out), "manifold[0]"))
    assert isinstance(s, BSplineSurface)
    g = rng.uniform(0.1, 0.9, (200, 2))
    Q = s.points(g)
    assert np.max(np.abs(Q[:, 2] - (0.8 + ((Q[:, 0] - 0.85) ** 2 - Q[:, 1] ** 2) / 0.6))) < 2e-4
