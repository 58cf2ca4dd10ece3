"""``vfix play``: a browser playground — drag the hand, feel the fixture hold, live.

:mod:`vfix.play.session` holds the state (scenario, hand, pushes, history, recording) and runs
without a browser; :mod:`vfix.play.pacing` paces the loop to the wall clock;
:mod:`vfix.play.geometry` meshes the fixture; :mod:`vfix.play.app` is the viser UI (extra
``pip install 'vfix[play]'``).
"""

from vfix._lazy import lazy_exports

__getattr__, __all__ = lazy_exports(
    __name__,
    {
        "PlaySession": ".session",
        "FixtureSettings": ".session",
        "Readout": ".session",
        "RealTimePacer": ".pacing",
        "serve": ".app",
        "PlayApp": ".app",
    },
)
