"""Figures from synthetic logs: every panel has data and labelled axes; files are readable."""

from __future__ import annotations

import math
from types import SimpleNamespace

import matplotlib.image as mpimg
import numpy as np
import pytest

from vfix.control.gains import Impedance
from vfix.control.references import SinusoidalDeviation
from vfix.errors import ConfigurationError
from vfix.geometry import Circle, Cylinder, Paraboloid, Plane
from vfix.report.figures import (
    build_figures,
    guidance_figures,
    region_figures,
    save_figures,
)
from vfix.sim.log import SimLog

DT = 1e-3
CENTER = np.array([0.83, 0.0, 0.9])
RADIUS = 0.15


def make_log(p, *, k, mode=None, mode_names=(), seed=0):
    """Synthetic SimLog around a manifold with telemetry of a k-dimensional manifold law."""
    rng = np.random.default_rng(seed)
    n = p.shape[0]
    t = np.arange(n) * DT
    wrench = np.zeros((n, 6))
    wrench[:, :3] = 5.0 * np.column_stack([np.sin(t), np.cos(t), -np.sin(2 * t)])
    wrench[:, 3:] = 0.2 * rng.standard_normal((n, 3))
    eta = np.column_stack([0.1 * t] * k)
    tel = {
        "eta": eta,
        "eta_ref": eta + 1e-4,
        "xi": np.zeros((n, 3 - k)),
        "xi_ref": 1e-4 * np.sin(np.column_stack([t] * (3 - k))),
        "phi_pd": 1e-3 * np.column_stack([np.sin(t), np.cos(t), t]),
    }
    tau = np.column_stack([np.sin(t + i) for i in range(6)])
    return SimLog(
        t=t,
        q=np.zeros((n, 6)),
        dq=np.zeros((n, 6)),
        p_tcp=p,
        R_tcp=np.repeat(np.eye(3)[None], n, axis=0),
        v_tcp=np.zeros((n, 3)),
        omega_tcp=np.zeros((n, 3)),
        wrench_true=wrench,
        wrench_meas=wrench.copy(),
        wrench_sensor=wrench.copy(),
        command=np.zeros((n, 6)),
        tau=tau,
        mode=np.zeros(n, dtype=np.int64) if mode is None else mode,
        mode_names=list(mode_names),
        telemetry=tel,
        meta={"dt": DT},
    )


def circle_points(n, radial=None):
    th = np.linspace(0.0, 2.5 * math.pi, n)
    r = RADIUS + (np.zeros(n) if radial is None else radial)
    return np.column_stack(
        [CENTER[0] + r * np.cos(th), CENTER[1] + r * np.sin(th), np.full(n, CENTER[2])]
    )


def assert_panels_have_data_and_labels(fig, n_axes, three_d=False):
    axes = fig.get_axes()
    assert len(axes) == n_axes
    for ax in axes:
        assert ax.get_xlabel().strip() and ax.get_ylabel().strip(), ax.get_title()
        if three_d:
            assert ax.get_zlabel().strip()
        lines = [ln for ln in ax.get_lines() if np.size(ln.get_xdata()) > 1]
        assert lines or ax.collections, f"panel {ax.get_title()!r} has no data"
        for ln in lines:
            assert np.any(np.isfinite(np.asarray(ln.get_ydata(), dtype=float)))


def test_guidance_figures_for_ex1_have_six_labelled_panels_with_data():
    circle = Circle(CENTER, RADIUS, orientation=[0.0, math.pi / 4, math.pi - 0.1])
    log = make_log(circle_points(800), k=1)
    figs = guidance_figures(log, circle, experiment="ex1", title="t")
    assert set(figs) == {"fig08_path", "fig09_states"}
    assert_panels_have_data_and_labels(figs["fig08_path"], 1, three_d=True)
    assert_panels_have_data_and_labels(figs["fig09_states"], 6)
    assert "Fig. 9" in figs["fig09_states"].get_suptitle()


def test_surface_figures_for_sec4_show_the_mesh_and_all_panels():
    surf = Paraboloid.paper()
    n = 600
    th = np.column_stack([np.linspace(-0.05, 0.05, n), 0.03 * np.sin(np.linspace(0, 6, n))])
    p = surf.points(th) + 1e-4 * surf.normal_at([0.0, 0.0])
    figs = guidance_figures(make_log(p, k=2), surf, experiment="sec4")
    assert set(figs) == {"fig06_surface", "fig07_states"}
    assert_panels_have_data_and_labels(figs["fig06_surface"], 1, three_d=True)
    assert figs["fig06_surface"].get_axes()[0].collections  # the mesh
    assert_panels_have_data_and_labels(figs["fig07_states"], 6)


def test_ex3_band_view_draws_min_and_max_radius_circles():
    circle = Circle(CENTER, RADIUS)
    n = 600
    t = np.arange(n) * DT
    dev = SinusoidalDeviation([0.02, 0.0], 0.5)
    log = make_log(circle_points(n, 0.02 * np.sin(math.pi * t)), k=1)
    built = SimpleNamespace(
        scenario=SimpleNamespace(name="x", title="x", data={"experiment": "ex3"}),
        manifolds=[circle],
        region=None,
        fixture=None,
        controller=SimpleNamespace(deviation=dev, impedance=Impedance.paper(), euler_mode=True),
        analysis={},
    )
    figs = build_figures(built, log)
    assert set(figs) == {"fig12_radius_band", "fig13_states"}
    ax = figs["fig12_radius_band"].get_axes()[0]
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert any("r_p,min" in s for s in labels) and any("r_p,max" in s for s in labels)
    r_lines = [ln for ln in ax.get_lines() if ln.get_label().startswith("r_p,m")]
    radii = sorted(
        float(np.max(np.hypot(ln.get_xdata() - CENTER[0], ln.get_ydata() - CENTER[1])))
        for ln in r_lines
    )
    assert radii == pytest.approx([RADIUS - 0.02, RADIUS + 0.02], abs=1e-6)
    assert_panels_have_data_and_labels(figs["fig13_states"], 6)


class _Patch:
    def __init__(self, surface, name, side):
        self.surface, self.name, self.feasible_side = surface, name, side


class _Region:
    """Stand-in for ForbiddenRegion: inside of a cylinder above a floor."""

    def __init__(self):
        self.cyl = Cylinder([0.9, 0.0, 0.7], [0.0, 0.0, 1.0], 0.2, height=0.4)
        self.floor = Plane([0.9, 0.0, 0.7], [0.0, 0.0, 1.0])
        self.patches = [_Patch(self.cyl, "cylinder", -1), _Patch(self.floor, "floor", 1)]

    def signed_distance(self, p):
        rho = math.hypot(p[0] - 0.9, p[1])
        return min(0.2 - rho, p[2] - 0.7)


def test_region_figures_have_the_3d_view_timeline_and_path_d_panels():
    n = 900
    t = np.arange(n) * DT
    ang = np.linspace(0.0, 1.0, n)
    rho = np.where(t < 0.3, 0.1 + 0.33 * t, 0.2)
    z = np.where(t < 0.3, 1.0, 1.0 - 0.4 * (t - 0.3))
    p = np.column_stack([0.9 + rho * np.cos(ang), rho * np.sin(ang), z])
    mode = np.where(t < 0.3, 0, 1).astype(np.int64)
    log = make_log(p, k=2, mode=mode, mode_names=["FREE", "SURFACE:cylinder"])
    segs = [("A", 0.0, 0.299), ("D", 0.3, 0.899)]
    figs = region_figures(log, _Region(), segments=segs, experiment="ex4")
    assert set(figs) == {"fig14_region", "fig14_states", "fig15_path_D"}
    assert_panels_have_data_and_labels(figs["fig14_region"], 1, three_d=True)
    assert_panels_have_data_and_labels(figs["fig14_states"], 2)
    assert_panels_have_data_and_labels(figs["fig15_path_D"], 4)
    texts = [tx.get_text() for tx in figs["fig14_states"].get_axes()[0].texts]
    assert texts == ["A", "D"]
    # panel (b) of path D: s_fr·ξ1 of the plant is 0 on the cylinder wall
    xi_line = figs["fig15_path_D"].get_axes()[1].get_lines()[0]
    np.testing.assert_allclose(xi_line.get_ydata(), 0.0, atol=1e-9)


def test_saved_png_files_are_readable_with_the_expected_pixel_size(tmp_path):
    circle = Circle(CENTER, RADIUS)
    figs = guidance_figures(make_log(circle_points(300), k=1), circle)
    files = save_figures(figs, tmp_path, dpi=50)
    assert sorted(f.name for f in files) == [
        "manifold.pdf", "manifold.png", "states.pdf", "states.png",
    ]  # fmt: skip
    for f in files:
        assert f.stat().st_size > 0
    for name, fig in figs.items():
        img = mpimg.imread(tmp_path / f"{name}.png")
        w, h = fig.get_size_inches() * 50
        assert img.shape[:2] == (round(h), round(w))


def test_save_figures_rejects_unknown_formats(tmp_path):
    with pytest.raises(ConfigurationError, match="formats"):
        save_figures({}, tmp_path, formats=("bmp",))
