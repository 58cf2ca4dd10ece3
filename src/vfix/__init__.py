"""vfix: virtual fixtures by path/surface following control with compliance control.

Implements Bischof, Glück, Böck, Kugi, "A Path/Surface Following Control Approach to Generate
Virtual Fixtures". Subpackages: geometry, robot, control, fixtures, sim, scenarios, report, cli.
"""

from vfix._cache import invalidate_stale_caches
from vfix._lazy import lazy_exports

invalidate_stale_caches()  # before any kernel loads its cache: numba does not track callees

__version__ = "0.1.0"

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        "Robot": ".robot",
        "errors": ".errors",
    },
)
__all__ = [*__all__, "__version__"]
