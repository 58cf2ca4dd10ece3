"""Simulated human operators: the wrench a hand applies at the tool centre point, one module
per operator type.

Every operator answers ``wrench(t, p, R, v, omega) -> (6,)`` (:mod:`.base`: world axes, about
the TCP point, from the PLANT's true TCP pose and twist at time t) and writes it once, as
``add_wrench(..., acc)``. Operators with state (noise filters, captured orientations, warm
starts) are cleared by ``reset()``; the runner calls it before a run.

* :class:`HandOperator` (:mod:`.hand`): a spring-damper pulling the tool towards a moving
  target, optional rotational spring-damper, force saturation and seeded tremor noise;
* :class:`ScriptedPush` (:mod:`.push`): a force along a world direction or a direction of the
  manifold frame at the TCP's closest point, with smooth ramps;
* :class:`ConstantWrench` (:mod:`.constant`): a constant wrench over a time window;
* :class:`TremorNoise` (:mod:`.noise`): seeded (optionally low-passed) random force;
* :class:`CompositeOperator` and :class:`ZeroOperator` (:mod:`.base`): the sum of several
  operators (also ``op1 + op2``), and none.

Performance (one call per 1 ms control sample): the hand, the manifold-frame push on the
built-in curves and surfaces and the noise each run in one ``@njit`` kernel call on a packed
float64 buffer; a sum adds its members into one buffer.
"""

from vfix.sim.operators.base import CompositeOperator, Operator, ZeroOperator
from vfix.sim.operators.constant import ConstantWrench
from vfix.sim.operators.hand import HandOperator, rotation_vector
from vfix.sim.operators.noise import NOISE_BLOCK, TremorNoise
from vfix.sim.operators.push import ScriptedPush, smooth_window

__all__ = [
    "NOISE_BLOCK",
    "CompositeOperator",
    "ConstantWrench",
    "HandOperator",
    "Operator",
    "ScriptedPush",
    "TremorNoise",
    "ZeroOperator",
    "rotation_vector",
    "smooth_window",
]
