"""Stand-ins of the vendor packages ur_rtde and pylibfranka, for tests. NOT a robot.

They implement the calls vfix's adapters make (same names, same signatures as ur_rtde 1.6.5 and
pylibfranka 0.21.3, checked against the installed packages by tests/test_drivers_faults.py), on
a tiny simulated arm (a joint integrator on a virtual clock, no physics beyond it), record
every command and inject faults: a dropped connection, a frozen (stale) or zero wrench, a
protective stop, a reflex, late ``readOnce`` / missed cycles. They are here, not in
``vfix.drivers``, because a user rehearses a hardware run with the simulated plant
(``vfix drive SCENARIO --robot sim``); these fakes only check that the adapters call the
vendors' APIs as documented and convert what comes back.
"""
