"""Forbidden-region controller against the MuJoCo plant (velocity servo, joint friction, F/T
sensor noise): Example 4 of the paper, a box corner pushed into at up to 100 N, and 50 seeded
randomized operator trials. Penetration is measured on the PLANT's TCP positions.

Plant. The kinematic laws assume an ideal velocity loop (q̇ = q̇_ref, (3)); how far a 100 N
push deflects the tool into the forbidden side is then set by the stiffness of the joint
velocity servos, not by the fixture logic (a_ξ hardly matters). The tests use a stiff
industrial drive: PI velocity loop at 100 Hz with the reflected rotor inertia of a geared arm
(armature 2.0/2.0/1.5 kg m² on the main axes, 0.3/0.3/0.2 on the wrist; a 1e-4 kg m² rotor
through a 1:150 gear is 2.25 kg m²). Measured for a 100 N push (0.1 s ramp) into a face of the
box corner: 30 Hz without armature 1.5–2.5 mm, 60 Hz with armature 0.16–0.34 mm, 80 Hz
0.03–0.12 mm, 100 Hz < 0.03 mm
(:func:`test_penetration_under_a_100N_push_shrinks_with_servo_stiffness`).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from vfix.fixtures.forbidden_region import ForbiddenRegionController
from vfix.fixtures.region import ForbiddenRegion
from vfix.robot import Robot
from vfix.sim.operator import CompositeOperator, HandOperator, ScriptedPush
from vfix.sim.plant import MujocoPlant, PlantConfig
from vfix.sim.runner import run
from vfix.sim.sensors import ForceTorqueSensor
from vfix.sim.trajectory import WaypointTrajectory

SIGMA_R = np.array([0.0, math.pi / 4.0, math.pi - 0.1])
CORNER = np.array([0.95, -0.05, 0.85])
STIFF_DRIVE = {"servo_bandwidth_hz": 100.0, "armature": (2.0, 2.0, 1.5, 0.3, 0.3, 0.2)}


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.builtin()


def make_plant(robot: Robot, q0: np.ndarray, seed: int = 0, **config) -> MujocoPlant:
    cfg = PlantConfig(command_mode="velocity", **(STIFF_DRIVE | config))
    sensor = ForceTorqueSensor(noise_std_force=0.3, noise_std_torque=0.02, seed=seed)
    plant = MujocoPlant.from_robot(robot, cfg, sensor=sensor)
    plant.reset(q0)
    return plant


def q_at(robot: Robot, p) -> np.ndarray:
    return robot.inverse_kinematics(np.asarray(p, dtype=float), SIGMA_R)


def state_sequence(log, names) -> list[str]:
    m = log.mode
    return [names[x] for x in m[np.r_[0, np.flatnonzero(np.diff(m)) + 1]]]


def quick_returns(log, window: float) -> int:
    """Switches back to the previous state within ``window`` [s] (chattering)."""
    m = log.mode
    idx = np.flatnonzero(np.diff(m)) + 1
    return sum(
        1 for u, v in itertools.pairwise(idx) if m[v] == m[u - 1] and log.t[v] - log.t[u] < window
    )


def test_example4_on_the_plant_visits_a_to_g_and_penetrates_less_than_0p1mm(robot):
    region = ForbiddenRegion.example4()
    ctrl = ForbiddenRegionController(robot, region, orientation_reference=SIGMA_R)
    p0 = [1.094, 0.02, 1.077]
    pts = [p0, [0.95, 0.0, 0.85], [0.95, 0.08, 0.85], [1.2, 0.05, 0.95], [1.15, 0.0, 0.6],
           [1.05, 0.0, 0.6], [1.0, 0.0, 1.0]]  # fmt: skip
    hand = HandOperator(
        300.0,
        10.0,
        WaypointTrajectory(pts, durations=1.0),
        max_force=100.0,
        force_noise_std=0.3,
        noise_cutoff_hz=10.0,
        seed=1,
    )
    log = run(make_plant(robot, q_at(robot, p0)), ctrl, hand, 6.5, robot=robot)
    pen = -region.signed_distances(log.p_tcp).min()
    assert pen <= 1e-4
    assert state_sequence(log, ctrl.mode_names) == [
        "FREE",
        "SURFACE:dome",
        "FREE",
        "SURFACE:cylinder",
        "EDGE:cylinder|floor",
        "SURFACE:floor",
        "FREE",
    ]


def _corner_operator() -> CompositeOperator:
    """The hand drags the tool onto face x, down to the edge x|z and along it into the vertex
    (≤ 30 N, ~0.2 m/s); once there, a scripted 70 N push into the face, the edge and the
    vertex: at most 100 N in total."""
    c = CORNER
    hand = HandOperator(
        250.0,
        15.0,
        WaypointTrajectory(
            c + np.array([[0.06, 0.06, 0.06], [-0.03, 0.06, 0.06], [-0.03, 0.06, -0.03],
                          [-0.03, -0.03, -0.03]]),
            durations=0.8,
        ),
        max_force=30.0,
        force_noise_std=0.5,
        noise_cutoff_hz=10.0,
        seed=3,
    )  # fmt: skip
    s3 = 1.0 / math.sqrt(3.0)
    return CompositeOperator(
        [
            hand,
            ScriptedPush(0.9, 0.5, [-1.0, 0.0, 0.0], 70.0, ramp=0.1),
            ScriptedPush(1.7, 0.5, [-1.0, 0.0, -1.0], 70.0, ramp=0.1),
            ScriptedPush(2.5, 0.6, [-s3, -s3, -s3], 70.0, ramp=0.1),
        ]
    )


def test_box_corner_pushes_at_100N_into_face_edge_and_vertex_stay_within_0p1mm(robot):
    region = ForbiddenRegion.box_corner(CORNER)
    ctrl = ForbiddenRegionController(robot, region, orientation_reference=SIGMA_R)
    q0 = q_at(robot, CORNER + np.array([0.06, 0.06, 0.06]))
    log = run(make_plant(robot, q0), ctrl, _corner_operator(), 3.2, robot=robot)
    assert np.linalg.norm(log.wrench_true[:, :3], axis=1).max() <= 100.0 + 1e-9
    pen = -region.signed_distances(log.p_tcp).min()
    assert pen <= 1e-4
    names = ctrl.mode_names
    at = {t: names[log.mode[round(t / log.dt)]] for t in (1.2, 2.0, 2.9)}
    assert at == {1.2: "SURFACE:x", 2.0: "EDGE:x|z", 2.9: "VERTEX:x|y|z"}
    assert quick_returns(log, 2.0 * ctrl.dwell_time) == 0


def test_fifty_random_operator_trials_on_the_plant_stay_within_0p2mm(robot):
    rng = np.random.default_rng(2024)
    region = ForbiddenRegion.box_corner(CORNER)
    ctrl = ForbiddenRegionController(robot, region, orientation_reference=SIGMA_R)
    plant = make_plant(robot, q_at(robot, CORNER + np.array([0.05, 0.05, 0.05])))
    worst = 0.0
    contacts = 0
    for trial in range(50):
        start = CORNER + rng.uniform(0.02, 0.08, 3)
        targets = [start] + [CORNER + rng.uniform(-0.05, 0.1, 3) for _ in range(3)]
        hand = HandOperator(
            rng.uniform(150.0, 400.0),
            rng.uniform(5.0, 20.0),
            WaypointTrajectory(targets, durations=0.5),
            max_force=100.0,
            force_noise_std=0.5,
            seed=trial,
        )
        plant.reset(q_at(robot, start))
        log = run(plant, ctrl, hand, 1.5, robot=robot)
        assert np.all(np.isfinite(log.p_tcp)) and np.all(np.isfinite(log.command))
        worst = max(worst, -region.signed_distances(log.p_tcp).min())
        assert quick_returns(log, 2.0 * ctrl.dwell_time) == 0, f"trial {trial} chatters"
        m = log.mode
        nonfree = np.flatnonzero(m != 0)
        if nonfree.size:
            # switches per contact event: at most entry, 4 feature changes, exit
            runs = np.split(nonfree, np.flatnonzero(np.diff(nonfree) > 1) + 1)
            for r in runs:
                seg = m[r[0] : r[-1] + 2]
                assert np.count_nonzero(np.diff(seg)) <= 6, f"trial {trial}"
            contacts += len(runs)
    assert worst <= 2e-4
    assert contacts >= 40  # the trials do hit the boundary


def test_penetration_under_a_100N_push_shrinks_with_servo_stiffness(robot):
    """The residual penetration is the velocity servo's compliance: the default 30 Hz loop
    without reflected rotor inertia yields mm, the stiff industrial drive < 0.1 mm."""
    region = ForbiddenRegion.box_corner(CORNER)
    pens: dict[str, float] = {"stiff": 0.0, "default": 0.0}
    for axis in range(3):  # a push normal to each face
        offset = np.full(3, 0.05)
        offset[axis] = 0.0005
        q0 = q_at(robot, CORNER + offset)
        direction = np.zeros(3)
        direction[axis] = -1.0
        push = ScriptedPush(0.1, 0.6, direction, 100.0, ramp=0.1)
        for label, cfg in (
            ("stiff", {}),
            ("default", {"servo_bandwidth_hz": 30.0, "armature": 0.0}),
        ):
            ctrl = ForbiddenRegionController(robot, region, orientation_reference=SIGMA_R)
            plant = make_plant(robot, q0, **cfg)
            log = run(plant, ctrl, push, 0.8, robot=robot, telemetry=False)
            pens[label] = max(pens[label], -region.signed_distances(log.p_tcp).min())
    assert pens["stiff"] <= 1e-4
    assert pens["default"] > 1e-3
