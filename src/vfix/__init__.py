"""vfix: virtual fixtures by path/surface following control with compliance control.

Implements Bischof, Glück, Böck, Kugi, "A Path/Surface Following Control Approach to Generate
Virtual Fixtures". Subpackages: geometry, robot, control, fixtures, sim, scenarios, report, cli.
"""

from vfix._lazy import lazy_exports

__version__ = "0.1.0"

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        "Robot": ".robot",
        "errors": ".errors",
    },
)
__all__ = [*__all__, "__version__"]
