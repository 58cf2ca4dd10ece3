"""Robot drivers: one robot-interface contract, the real-time runner, the hardware safety layer.

:mod:`vfix.drivers.contract` (the contract every robot implements), :mod:`vfix.drivers.sim`
(the MuJoCo plant in real time behind it), :mod:`vfix.drivers.runner` (the real-time loop),
:mod:`vfix.drivers.safety` (dry run, start-up checks, limits on top of the fixture), and the
vendor adapters ``vfix.drivers.ur`` (extra ``vfix[ur]``) and ``vfix.drivers.franka`` (extra
``vfix[franka]``). docs/hardware.md.
"""

from vfix._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        "CommandKind": ".contract",
        "JointLimits": ".contract",
        "RobotInterface": ".contract",
        "RobotReading": ".contract",
    },
)
