"""The forbidden-region state machine alone (vfix.fixtures.fr_decide.decide): each transition
of Fig. 3 and each edge of its hysteresis, on hand-made closest points (no robot, no law)."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from vfix.fixtures.fr_decide import (
    FREE_KEY,
    Decision,
    Kind,
    Limits,
    StateKey,
    decide,
    multipliers,
)

LIM = Limits(
    d_fr=1e-3,
    f_fr=2.0,
    dwell_time=0.02,
    lookahead=0.01,
    lookahead_speed=0.3,
    inv_landing_acceleration=1.0 / 6.0,
    penetrated_reach=0.02,
)
ZERO = (0.0, 0.0, 0.0)
LONG_AGO = -1.0  # t_enter: the dwell time has passed
EDGES = {(0, 1): 0, (0, 2): 1, (1, 2): 2}


@dataclass
class Contacts:
    """Closest points of M patches (the fields decide reads)."""

    normal: list
    dist: list
    sxi: list
    valid: list = None  # type: ignore[assignment]
    velocity_l: list = None  # type: ignore[assignment]
    near: list = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        M = len(self.normal)
        self.normal = [tuple(float(x) for x in n) for n in self.normal]
        self.valid = [True] * M if self.valid is None else self.valid
        self.velocity_l = [ZERO] * M if self.velocity_l is None else self.velocity_l
        self.near = list(range(M)) if self.near is None else self.near


def key_for(active, edges=EDGES, vertex=True):
    if not active:
        return FREE_KEY
    if len(active) == 1:
        return StateKey(Kind.SURFACE, active[0])
    if len(active) == 2:
        return StateKey(Kind.EDGE, edges[active]) if active in edges else None
    return StateKey(Kind.VERTEX, 0) if vertex and active == (0, 1, 2) else None


def surface(k: int) -> tuple[tuple[int, ...], StateKey]:
    return (k,), StateKey(Kind.SURFACE, k)


def unit(rng: np.random.Generator) -> np.ndarray:
    n = rng.normal(size=3)
    return n / np.linalg.norm(n)


def force_with_push(rng: np.random.Generator, n: np.ndarray, push: float) -> tuple:
    """A random force whose component along n is ``push`` [N]."""
    f = rng.normal(0.0, 5.0, 3)
    f += (push - n @ f) * n
    return tuple(f)


def one(n, dist, sxi=None, **kw) -> Contacts:
    return Contacts([n], [dist], [dist if sxi is None else sxi], **kw)


# ============================================================ FREE -> SURFACE
def test_nothing_near_stays_free_and_feasible():
    d = decide(
        (),
        FREE_KEY,
        LONG_AGO,
        Contacts([], [], [], near=[]),
        (0, 0, -50.0),
        ZERO,
        0.0,
        LIM,
        key_for,
    )
    assert d == Decision((), FREE_KEY, (), True)


def test_entry_needs_contact_distance_and_a_push_into_the_forbidden_side():
    rng = np.random.default_rng(1)
    for _ in range(300):
        n = unit(rng)
        dist = rng.uniform(0.0, 3e-3)
        push = rng.uniform(-20.0, 20.0)
        f = force_with_push(rng, n, push)
        d = decide((), FREE_KEY, LONG_AGO, one(n, dist), f, ZERO, 0.0, LIM, key_for)
        enters = dist < LIM.d_fr and push < 0.0  # at rest: the reach is d_fr
        assert (d.key == StateKey(Kind.SURFACE, 0)) == enters, (dist, push)
        assert d.feasible
        if enters:
            assert d.lam == pytest.approx((-push,))


@pytest.mark.parametrize("push", [0.0, 1e-9, 1.0, 1.999])
def test_a_push_inside_the_band_does_not_enter_a_static_patch(push):
    n = np.array([0.0, 0.0, 1.0])
    d = decide((), FREE_KEY, LONG_AGO, one(n, 1e-4), (0.0, 0.0, push), ZERO, 0.0, LIM, key_for)
    assert d.key == FREE_KEY


def test_lookahead_reach_grows_with_the_approach_speed_up_to_the_cap():
    n = np.array([0.0, 0.0, 1.0])
    f = (0.0, 0.0, -5.0)
    for speed in (0.0, 0.05, 0.2, 0.3, 0.6, 2.0):
        va = min(speed, LIM.lookahead_speed)
        reach = LIM.d_fr + va * (LIM.lookahead + va * LIM.inv_landing_acceleration)
        v = (0.0, 0.0, -speed)
        inside = decide((), FREE_KEY, LONG_AGO, one(n, reach * (1 - 1e-9)), f, v, 0.0, LIM, key_for)
        outside = decide(
            (), FREE_KEY, LONG_AGO, one(n, reach * (1 + 1e-9)), f, v, 0.0, LIM, key_for
        )
        assert inside.key.kind is Kind.SURFACE and outside.key == FREE_KEY, speed
    # moving away from the patch: no look-ahead
    d = decide((), FREE_KEY, LONG_AGO, one(n, 1.5e-3), f, (0, 0, 0.5), 0.0, LIM, key_for)
    assert d.key == FREE_KEY


def test_a_patch_advancing_towards_the_tool_enters_inside_the_band():
    n = np.array([0.0, 0.0, 1.0])
    f = (0.0, 0.0, 1.0)  # 0 <= push < f_fr
    moving = one(n, 5e-4, velocity_l=[(0.0, 0.0, 0.01)])
    receding = one(n, 5e-4, velocity_l=[(0.0, 0.0, -0.01)])
    assert decide((), FREE_KEY, LONG_AGO, moving, f, ZERO, 0.0, LIM, key_for).key.kind is (
        Kind.SURFACE
    )
    assert decide((), FREE_KEY, LONG_AGO, receding, f, ZERO, 0.0, LIM, key_for).key == FREE_KEY


def test_a_penetrated_patch_enters_inside_the_band_after_the_dwell_and_only_near():
    n = np.array([0.0, 0.0, 1.0])
    f = (0.0, 0.0, 1.0)  # 0 <= push < f_fr
    shallow = one(n, 5e-3, sxi=-5e-3)
    deep = one(n, 0.05, sxi=-0.05)  # behind the patch, farther than penetrated_reach
    d = decide((), FREE_KEY, LONG_AGO, shallow, f, ZERO, 1.0, LIM, key_for)
    assert d.key.kind is Kind.SURFACE and not d.feasible
    d = decide((), FREE_KEY, 1.0 - 0.5 * LIM.dwell_time, shallow, f, ZERO, 1.0, LIM, key_for)
    assert d.key == FREE_KEY and not d.feasible  # waits for the dwell time
    d = decide((), FREE_KEY, LONG_AGO, deep, (0.0, 0.0, -5.0), ZERO, 1.0, LIM, key_for)
    assert d.key == FREE_KEY and not d.feasible  # never pulled back through the patch


def test_pinned_patches_are_never_entered_and_do_not_make_the_point_forbidden():
    n = np.array([0.0, 0.0, 1.0])
    c = one(n, 1e-4, sxi=-1e-4, valid=[False])
    d = decide((), FREE_KEY, LONG_AGO, c, (0.0, 0.0, -10.0), ZERO, 0.0, LIM, key_for)
    assert d.key == FREE_KEY and d.feasible


# ============================================================ SURFACE -> FREE
def test_release_needs_a_pull_beyond_f_fr_and_the_dwell_time():
    rng = np.random.default_rng(2)
    active, key = surface(0)
    for _ in range(300):
        n = unit(rng)
        lam = rng.uniform(-6.0, 6.0)
        f = force_with_push(rng, n, -lam)
        since = rng.uniform(0.0, 2.0 * LIM.dwell_time)
        d = decide(active, key, 1.0 - since, one(n, 0.0), f, ZERO, 1.0, LIM, key_for)
        released = lam < -LIM.f_fr and since >= LIM.dwell_time - 1e-12
        assert (d.key == FREE_KEY) == released, (lam, since)
        if not released:
            assert d.key is key and d.lam == pytest.approx((lam,))


@pytest.mark.parametrize("pull", [0.0, 1.0, 1.999999, 2.0])
def test_a_pull_inside_the_band_holds_the_surface(pull):
    active, key = surface(0)
    n = (0.0, 0.0, 1.0)
    d = decide(active, key, LONG_AGO, one(n, 0.0), (0.0, 0.0, pull), ZERO, 1.0, LIM, key_for)
    assert d.key is key


def test_the_dwell_edge_is_exact():
    active, key = surface(0)
    n = (0.0, 0.0, 1.0)
    f = (0.0, 0.0, 10.0)
    t = 1.0
    before = decide(active, key, t - LIM.dwell_time + 1e-9, one(n, 0.0), f, ZERO, t, LIM, key_for)
    at = decide(active, key, t - LIM.dwell_time, one(n, 0.0), f, ZERO, t, LIM, key_for)
    assert before.key is key and at.key == FREE_KEY


def test_sliding_beyond_the_patch_releases_it_after_the_dwell_even_under_a_push():
    active, key = surface(0)
    c = one((0.0, 0.0, 1.0), 1e-3, valid=[False])
    f = (0.0, 0.0, -30.0)
    assert decide(active, key, LONG_AGO, c, f, ZERO, 1.0, LIM, key_for).key == FREE_KEY
    assert decide(active, key, 1.0, c, f, ZERO, 1.0, LIM, key_for).key is key


# ============================================================ edges and vertices
CORNER = Contacts([(1, 0, 0), (0, 1, 0), (0, 0, 1)], [4e-4] * 3, [4e-4] * 3)


def test_a_corner_is_entered_in_one_decision():
    for f, expected in (
        ((-5.0, 0.0, -5.0), StateKey(Kind.EDGE, 1)),
        ((-5.0, -5.0, 1.0), StateKey(Kind.EDGE, 0)),
        ((-5.0, -5.0, -5.0), StateKey(Kind.VERTEX, 0)),
        ((-5.0, 0.0, 5.0), StateKey(Kind.SURFACE, 0)),
    ):
        d = decide((), FREE_KEY, LONG_AGO, CORNER, f, ZERO, 0.0, LIM, key_for)
        assert d.key == expected, f
        assert d.active == tuple(sorted(d.active))
        assert len(d.lam) == len(d.active)


def test_a_set_without_an_edge_or_vertex_is_not_entered():
    f = (-5.0, -6.0, -7.0)
    no_vertex = decide(
        (), FREE_KEY, LONG_AGO, CORNER, f, ZERO, 0.0, LIM, lambda a: key_for(a, vertex=False)
    )
    assert no_vertex.key.kind is Kind.EDGE
    no_edges = decide(
        (), FREE_KEY, LONG_AGO, CORNER, f, ZERO, 0.0, LIM, lambda a: key_for(a, edges={})
    )
    assert no_edges.key == StateKey(Kind.SURFACE, 2)  # the most strongly pushed patch


def test_edge_release_of_orthogonal_patches_is_the_papers_per_surface_rule():
    rng = np.random.default_rng(3)
    c = Contacts([(1, 0, 0), (0, 0, 1)], [0.0, 0.0], [0.0, 0.0])
    edges = {(0, 1): 0}
    key = StateKey(Kind.EDGE, 0)
    for _ in range(200):
        f = tuple(rng.uniform(-8.0, 8.0, 3))
        d = decide((0, 1), key, LONG_AGO, c, f, ZERO, 1.0, LIM, lambda a: key_for(a, edges))
        kept = tuple(k for k, n in enumerate(c.normal) if np.dot(n, f) <= LIM.f_fr)
        assert d.active == kept, f


def test_multipliers_balance_the_force_along_the_active_normals():
    rng = np.random.default_rng(4)
    for m in (1, 2, 3):
        for _ in range(50):
            N = [tuple(unit(rng)) for _ in range(m)]
            f = tuple(rng.normal(0.0, 5.0, 3))
            lam = multipliers(N, list(range(m)), f)
            u = np.array(f) + sum(lk * np.array(n) for lk, n in zip(lam, N, strict=True))
            A = np.array(N)
            if np.linalg.matrix_rank(A) == m:
                assert np.allclose(A @ u, 0.0, atol=1e-9)  # u moves within the state


def test_decide_is_pure():
    rng = np.random.default_rng(5)
    for _ in range(50):
        c = Contacts(
            [tuple(unit(rng)) for _ in range(3)],
            list(rng.uniform(0, 2e-3, 3)),
            list(rng.uniform(-1e-3, 2e-3, 3)),
        )
        before = copy.deepcopy(c)
        f = tuple(rng.normal(0.0, 5.0, 3))
        a = decide((), FREE_KEY, LONG_AGO, c, f, ZERO, 0.0, LIM, key_for)
        b = decide((), FREE_KEY, LONG_AGO, c, f, ZERO, 0.0, LIM, key_for)
        assert a == b and c == before
        assert a.feasible == all(not (v and s < 0.0) for v, s in zip(c.valid, c.sxi, strict=True))
        assert all(math.isfinite(x) for x in a.lam)
