"""Manifold coordinates and control laws: dynamic/kinematic SFC and PFC, impedance references,
singularity-free orientation laws and Cartesian admittance control (Sec. II, App. A/B)."""

from vfix._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        # manifold coordinates
        "ManifoldState": ".manifold_state",
        "SurfaceCoordinates": ".surface_coordinates",
        "PathCoordinates": ".path_coordinates",
        # gains and impedance parameters
        "AdmittanceGains": ".gains",
        "DynamicGains": ".gains",
        "FrictionCompensation": ".gains",
        "Impedance": ".gains",
        "ImpedanceParams": ".gains",
        "KinematicGains": ".gains",
        "triple_pole_gains": ".gains",
        # impedance references
        "ImpedanceFilter": ".impedance",
        "ImpedanceSample": ".impedance",
        "identify_impedance": ".impedance",
        # orientation laws
        "CompliantOrientation": ".orientation",
        "compliance_torque": ".orientation",
        "compliant_frame": ".orientation",
        "dynamic_orientation_input": ".orientation",
        "euler_difference": ".orientation",
        "kinematic_orientation_input": ".orientation",
        "orientation_error": ".orientation",
        "relative_euler_rates": ".orientation",
        # references
        "ConstantDeviation": ".references",
        "Deviation": ".references",
        "DeviationSample": ".references",
        "FunctionDeviation": ".references",
        "OrientationReference": ".references",
        "SinusoidalDeviation": ".references",
        "ZeroDeviation": ".references",
        # controllers
        "Controller": ".controller",
        "ControllerBase": ".contract",
        "ControllerAdapter": ".contract",
        "ForwardingController": ".contract",
        "as_controller": ".contract",
        "ManifoldController": ".controller",
        "DynamicManifoldController": ".controller",
        "KinematicManifoldController": ".controller",
        "ReferenceState": ".controller",
        "DynamicSFC": ".sfc",
        "KinematicSFC": ".sfc",
        "DynamicPFC": ".pfc",
        "KinematicPFC": ".pfc",
        "AdmittanceController": ".admittance",
        "SetpointController": ".setpoint",
        # redundant arms (n > 6): the null-space behaviour of the manifold laws
        "NullSpace": ".redundancy",
    },
)
