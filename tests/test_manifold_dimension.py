"""One curve-or-surface check (vfix.geometry.manifold) serves the report, the baselines and the
controllers: each refuses a non-manifold with a ConfigurationError naming the value."""

from __future__ import annotations

import pytest

from vfix.baselines._common import ManifoldTracker
from vfix.errors import ConfigurationError
from vfix.geometry import Circle, Plane
from vfix.geometry.manifold import manifold_dimension
from vfix.report.metrics import manifold_dimension as report_manifold_dimension


class NotAManifold:
    k = 3

    def __repr__(self) -> str:
        return "NotAManifold(k=3)"


def test_curves_are_1_surfaces_are_2() -> None:
    assert manifold_dimension(Circle(center=[0, 0, 0], radius=0.1, normal=[0, 0, 1])) == 1
    assert manifold_dimension(Plane([0, 0, 0], [0, 0, 1])) == 2
    assert report_manifold_dimension is manifold_dimension


@pytest.mark.parametrize("value", [NotAManifold(), object(), None])
def test_anything_else_is_refused_naming_the_value(value: object) -> None:
    with pytest.raises(ConfigurationError, match="Curve \\(k=1\\) or Surface \\(k=2\\)") as err:
        manifold_dimension(value)
    assert repr(value) in str(err.value)


def test_the_baselines_use_the_same_check() -> None:
    with pytest.raises(ConfigurationError, match="NotAManifold\\(k=3\\)"):
        ManifoldTracker(NotAManifold())
