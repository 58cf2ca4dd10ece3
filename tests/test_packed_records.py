"""The packed kernel arrays of the built-in curves and surfaces are named records.

A curve travels to its kernels as two plain arrays (``meta``: the words of one ``CURVE_META``
record, ``data``: the curve's arrays one after the other) and is read back as one
``CurveArrays``; a surface as one float64 vector ``prm``: a ``SURFACE_HEADER`` record, the
kind's parameter record, then its arrays. These tests check that the names say what the
objects are.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vfix._jit import python_function
from vfix.geometry import _curve_kernels as ck
from vfix.geometry import _surface_kernels as sk
from vfix.geometry import kernels as gk
from vfix.geometry.bspline_surface import BSplineSurface
from vfix.geometry.circle import Circle
from vfix.geometry.cylinder import Cylinder
from vfix.geometry.graph_surface import GraphSurface
from vfix.geometry.helix import Helix
from vfix.geometry.line import Line
from vfix.geometry.paraboloid import Paraboloid
from vfix.geometry.plane import Plane
from vfix.geometry.revolution import RevolutionSurface
from vfix.geometry.sphere import Sphere
from vfix.geometry.spline_curve import CubicSplineCurve

_LOOP = np.array([[0.2, 0, 0], [0, 0.2, 0.02], [-0.2, 0, 0], [0, -0.2, -0.02], [0.2, 0, 0]])
CURVES = {
    "line": lambda: Line([0, 0, 0], [0.3, 0.1, 0.0]),
    "circle": lambda: Circle([0.1, 0.0, 0.2], 0.15, normal=[0, 0.2, 1.0]),
    "helix": lambda: Helix([0, 0, 0], 0.1, 0.05, 2.0),
    "spline": lambda: CubicSplineCurve(np.array([[0, 0, 0], [0.1, 0.05, 0], [0.2, 0, 0.05]])),
    "closed spline": lambda: CubicSplineCurve(_LOOP, closed=True),
}


@pytest.mark.parametrize("name", list(CURVES))
def test_a_curves_unpacked_arrays_name_its_scalars_and_view_its_data(name):
    curve = CURVES[name]()
    meta, data = gk.curve_arrays(curve)
    assert meta.dtype == np.int64 and data.dtype == np.float64  # two plain arrays travel
    head = meta.view(ck.CURVE_META)[0]
    c = python_function(gk.curve_unpack)(meta, data)
    assert isinstance(c, gk.CurveArrays)
    assert c.kind == curve._kind == head["kind"]
    assert bool(c.closed) == curve.closed
    assert (c.lo, c.hi) == (curve._lo, curve._hi) == (head["lo"], head["hi"])
    assert c.total == curve.length
    arrays = (c.par, c.knots, c.coef, c.fgrid, c.fcoef, c.cum, c.samp_t, c.samp_p)
    # views into data, laid end to end, covering it exactly
    assert all(np.shares_memory(a, data) for a in arrays)
    assert sum(a.size for a in arrays) == data.size
    assert c.coef.shape == (4, head["m_coef"], 3) and c.fcoef.shape == (6, head["m_fcoef"], 3)
    assert c.samp_p.shape == (head["n_samp"], 3)
    # the sampled points of the global search (splines; the closed forms have a dummy) are
    # points of the curve
    for t, p in zip(c.samp_t if c.samp_t.size > 1 else (), c.samp_p, strict=False):
        assert np.allclose(curve.derivatives(t)[0], p, atol=1e-12)


def test_the_compiled_unpack_reads_the_same_record_as_python():
    curve = CURVES["spline"]()
    meta, data = gk.curve_arrays(curve)
    head = meta.view(ck.CURVE_META)[0]
    # the compiled entry point reads lo, hi and total through unpack: s(hi) is the length
    assert ck.k_arc(meta, data, float(head["hi"])) == pytest.approx(head["total"], rel=1e-12)
    assert ck.k_arc(meta, data, float(head["lo"])) == 0.0


_Z = np.linspace(0.0, 0.3, 7)
_G = np.linspace(0.0, 1.0, 5)
_P = np.concatenate(
    [np.stack(np.meshgrid(0.4 * _G, 0.3 * _G, indexing="ij"), -1), np.zeros((5, 5, 1))], -1
)
SURFACES = {
    "plane": lambda: Plane([0.1, 0, 0.2], [0.1, 0.2, 1.0], bounds=[[-0.1, 0.1], [-0.2, 0.05]]),
    "sphere": lambda: Sphere([0, 0.1, 0.3], 0.2),
    "cylinder": lambda: Cylinder([0, 0, 0], [0.2, 0, 1], 0.15, height=0.4),
    "paraboloid": lambda: Paraboloid([0, 0, 0], [0, 0, 1], 2.0),
    "revolution": lambda: RevolutionSurface(
        np.c_[_Z, 0.1 + 0.05 * np.sin(6 * _Z)], [0, 0, 0], [0, 0, 1]
    ),
    "polynomial": lambda: GraphSurface.polynomial(np.array([[0.0, 0.1], [0.2, -0.3], [1.0, 0]])),
    "b-spline": lambda: BSplineSurface(_P),
}


@pytest.mark.parametrize("name", list(SURFACES))
def test_a_surfaces_header_record_is_its_domain_and_closed_flags(name):
    srf = SURFACES[name]()
    prm, kind, bounds = gk.surface_arrays(srf)
    assert kind == srf._kind
    hd = python_function(sk.header)(prm)
    box = (hd["lo1"], hd["hi1"], hd["lo2"], hd["hi2"])
    assert box == tuple(srf.domain.ravel()) == tuple(bounds)
    assert (hd["closed1"] == 1.0, hd["closed2"] == 1.0) == srf.closed


def _params(srf, dtype):
    return srf._prm[sk.HDR : sk.HDR + dtype.itemsize // 8].view(dtype)[0]


def test_the_parameter_records_hold_the_surfaces_attributes_by_name():
    sph = SURFACES["sphere"]()
    rec = _params(sph, sk.SPHERE_PARAMS)
    assert np.array_equal(rec["center"], sph.center) and rec["radius"] == sph.radius
    assert np.array_equal(rec["pole_axis"], sph.pole_axis)
    cyl = SURFACES["cylinder"]()
    rec = _params(cyl, sk.CYLINDER_PARAMS)
    assert np.array_equal(rec["point"], cyl.point) and rec["radius"] == cyl.radius
    assert np.array_equal(rec["axis"], cyl.axis)
    par = SURFACES["paraboloid"]()
    rec = _params(par, sk.PARABOLOID_PARAMS)
    assert np.array_equal(rec["apex"], par.apex) and rec["a"] == par.a
    pl = SURFACES["plane"]()
    rec = _params(pl, sk.PLANE_PARAMS)
    assert np.array_equal(rec["origin"], pl.origin) and np.array_equal(rec["normal"], pl.normal)
    # σ(θ) of the kernels is built from these fields: the plane's σ(0.05, -0.1)
    jet = pl.derivatives([0.05, -0.1])
    assert np.allclose(jet[0], pl.origin + 0.05 * pl.u - 0.1 * pl.v, atol=1e-15)


def test_the_variable_length_kinds_name_their_sizes():
    gs = SURFACES["polynomial"]()
    rec = _params(gs, sk.POLY_GRAPH_PARAMS)
    assert (rec["nx"], rec["ny"]) == gs.coefficients.shape
    bs = SURFACES["b-spline"]()
    rec = _params(bs, sk.BSPLINE_PARAMS)
    assert (rec["nu"], rec["nv"]) == bs.control_points.shape[:2]
    nu, nv = bs.control_points.shape[:2]
    assert bs._prm.size == sk.HDR + 2 + (nu + 4) + (nv + 4) + 3 * nu * nv
    rv = SURFACES["revolution"]()
    rec = _params(rv, sk.REVOLUTION_PARAMS)
    m = int(rec["n_breaks"])
    assert m >= 2 and rv._prm.size == sk.HDR + 13 + m + 4 * (m - 1)
    assert np.array_equal(rec["axis"], rv.axis)
    assert math.isfinite(rv.derivatives([0.3, 0.1])[0][0])
