"""Simulated plant (MuJoCo), force/torque sensor, operator models, fixed-step runner and logs.

The only vfix package that imports MuJoCo (lazily: ``import vfix.sim`` alone does not).
"""

from vfix._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        # plant
        "MujocoPlant": ".plant",
        "PlantConfig": ".plant",
        "Measurement": ".plant",
        # sensor
        "ForceTorqueSensor": ".sensors",
        "SensorFault": ".sensors",
        "sensor_wrench_from_world": ".sensors",
        "world_wrench_from_sensor": ".sensors",
        # operators
        "Operator": ".operators",
        "HandOperator": ".operators",
        "ScriptedPush": ".operators",
        "ConstantWrench": ".operators",
        "CompositeOperator": ".operators",
        "TremorNoise": ".operators",
        "ZeroOperator": ".operators",
        # trajectories
        "Trajectory": ".trajectory",
        "ConstantTarget": ".trajectory",
        "WaypointTrajectory": ".trajectory",
        "FunctionTrajectory": ".trajectory",
        "CircleTrajectory": ".trajectory",
        # runner and logs
        "run": ".runner",
        "SimLog": ".log",
        "load_log": ".log",
    },
)
