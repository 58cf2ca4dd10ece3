"""Robot model on Pinocchio: kinematics, dynamics, friction, IK, built-in six-axis arm."""

from vfix._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        "Robot": ".robot",
        "RobotState": ".robot",
        "JointFriction": ".friction",
        "builtin_description_path": ".builtin",
        "builtin_arm": ".builtin",
        "BuiltinArm": ".builtin",
        "BUILTIN_ARMS": ".builtin",
        "builtin_dh_table": ".builtin",
        "DHTable": ".builtin",
        "inverse_kinematics": ".ik",
        "IKResult": ".ik",
        "check_reachability": ".reachability",
        "scene_samples": ".reachability",
        "SceneReach": ".reachability",
    },
)
