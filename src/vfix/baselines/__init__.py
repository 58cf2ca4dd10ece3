"""Baseline virtual-fixture methods of the paper's Sec. I taxonomy, behind the same Controller
protocol as the PFC/SFC laws (velocity command).

* :class:`ProximitySpringFixture` — (i) a spring–damper on the constraint distance on top of a
  Cartesian admittance (soft only);
* :class:`QPFixture` — (iv) constrained joint-velocity optimization, one QP per sample
  (needs ``pip install 'vfix[qp]'``);
* :class:`ReferenceDirectionFixture` — (v) the operator force projected onto the manifold's
  tangent as velocity reference, with a proportional pull towards it;
* :class:`DQRoboticsFixture` — a peer implementation: DQ Robotics' vector-field inequalities
  with the peer's kinematics, distance Jacobians and quadprog solver (needs
  ``pip install 'vfix[peers]'``);

The side-by-side comparison of a scenario's fixture with these (``vfix compare``) runs
scenarios: :func:`vfix.scenarios.compare.compare` (this package imports nothing above
control, geometry and robot; docs/architecture.md).

See ``docs/baselines.md``.
"""

from vfix._lazy import lazy_exports

_lazy_getattr, __all__ = lazy_exports(
    __name__,
    {
        "DQRoboticsFixture": ".dqrobotics_vfi",
        "ManifoldTracker": "._common",
        "RegionTracker": "._common",
        "ProximitySpringFixture": ".proximity_spring",
        "QPConstraints": ".qp_fixture",
        "QPFixture": ".qp_fixture",
        "ReferenceDirectionFixture": ".reference_direction",
    },
)


_MOVED = {"compare", "run_comparison"}  # moved to vfix.scenarios.compare (issue 12 layering)


def __getattr__(name: str) -> object:
    if name in _MOVED:
        raise AttributeError(
            f"vfix.baselines.{name} moved to vfix.scenarios.compare: use "
            f"'from vfix.scenarios.compare import {name}' (same arguments)"
        )
    return _lazy_getattr(name)
