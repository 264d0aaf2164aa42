"""Slopes are surfaces: the compliant model on a plane (incline, course), with load transfer, a held course
(crab), and the three reasons a point is infeasible. Closed forms where there are any; today's 1-D model as a
regression fixture on the fall line."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from hexcot.costmodel import ParameterError, RobotParams, Surface, simulate
from hexcot.costmodel import _kernels as K
from hexcot.costmodel.compliant import Plane, pack_params, plane_of
from hexcot.costmodel.params import PAPER_MODE, G

FIXTURE = json.loads((Path(__file__).parent / "fixtures" / "course0_regression.json").read_text())
PAPER = RobotParams(**PAPER_MODE)


@pytest.mark.parametrize("case", FIXTURE["cases"], ids=lambda c: f"{c['slope_rad']}-{c['mu']}-{c.get('freq_hz', 10)}")
def test_fall_line_without_load_transfer_is_the_1d_model_bit_for_bit(case):
    robot = PAPER.replace(freq=case.get("freq_hz", 10.0))
    surface = Surface(case["mu"], case["k_s_n_per_m"])
    lam = case["slope_rad"]
    on_plane = simulate(robot, surface, incline=abs(lam), course=0 if lam >= 0 else math.pi)
    for r in (simulate(robot, surface, lam), on_plane):
        assert r.feasible == case["feasible"] and r.cycles == case["cycles"]
        for key in ("speed_mps", "cot", "cot_no_regen", "coc", "input_j", "sliding_j", "gravity_j", "elastic_j"):
            want = case[key]
            got = getattr(r, key)
            assert (not math.isfinite(got)) if want is None else got == want, key
        assert r.crab == 0.0


def test_plane_geometry_follows_the_conventions():
    p = Plane(0.3, 1.0)
    assert p.along_slope == pytest.approx(math.atan(math.tan(0.3) * math.cos(1.0)), rel=1e-15)
    assert p.cross_slope == pytest.approx(math.atan(math.tan(0.3) * math.sin(1.0)), rel=1e-15)
    sa, sl, cn = p.gravity_components()
    # Per metre walked in the plane the robot rises sin(incline) cos(c'); its map slope is the along-path slope.
    assert sa == pytest.approx(math.sin(p.along_slope), rel=1e-12)
    assert sa**2 + sl**2 == pytest.approx(math.sin(0.3) ** 2, rel=1e-12) and cn == math.cos(0.3)
    assert Plane.from_slope(-0.2) == Plane(0.2, math.pi) and plane_of(0.2) == Plane(0.2, 0.0)
    with pytest.raises(ParameterError, match="'incline' must be finite and >= 0"):
        Plane(-0.1, 0.0)
    with pytest.raises(ParameterError, match="not both"):
        simulate(slope=0.1, incline=0.1)


@pytest.mark.parametrize("course", [0.0, math.pi / 4, math.pi / 2, -math.pi / 2, 3 * math.pi / 4, math.pi])
@pytest.mark.parametrize("mu", [0.3, 0.5])
def test_static_sliding_limit_is_tan_incline_equal_mu_on_every_course(mu, course):
    limit = math.atan(mu)
    surface = Surface(mu, 100.0)
    params = [pack_params(RobotParams(), surface, Plane(limit * f, course)) for f in (0.98, 1.02)]
    below, above = (K.slides(p, K.LEGS, K.TRIPODS, 200, 3.0) for p in params)
    assert not below and above
    assert simulate(surface=surface, incline=limit * 1.02, course=course).reason == "slides"


def test_tripod_loads_balance_the_weight_and_its_moments():
    robot = RobotParams(com_height=0.02)
    p = pack_params(robot, Surface(), Plane(0.3, 1.0))
    loads = np.empty(3)
    for tripod in K.TRIPODS:
        for th in (0.0, -0.3):
            K.tripod_loads(p, K.LEGS, tripod, th, loads)
            x = K.LEGS[tripod, 0] * robot.hip_spacing
            y = K.LEGS[tripod, 1] * robot.width / 2 + K.LEGS[tripod, 2] * robot.leg_length
            f_world = robot.mass * G * np.array([p[K.P_SIN_ALONG], -p[K.P_SIN_LAT]])
            c, s = math.cos(th), math.sin(th)
            fb = np.array([c * f_world[0] + s * f_world[1], -s * f_world[0] + c * f_world[1]])
            assert loads.sum() == pytest.approx(robot.mass * G * math.cos(0.3), rel=1e-12)
            assert x @ loads == pytest.approx(-robot.com_height * fb[0], abs=1e-15)
            assert y @ loads == pytest.approx(-robot.com_height * fb[1], abs=1e-15)
    # No centre-of-mass height: the paper's 1/4, 1/2, 1/4 on any plane.
    K.tripod_loads(pack_params(PAPER, Surface(), Plane(0.3, 1.0)), K.LEGS, K.TRIPODS[0], 0.0, loads)
    n = PAPER.mass * G * math.cos(0.3)
    np.testing.assert_allclose(loads, [0.25 * n, 0.5 * n, 0.25 * n], rtol=1e-15)


@pytest.mark.parametrize(
    "course, tan_limit",
    [(math.pi / 2, "roll"), (0.0, "pitch")],
)
def test_a_tall_robot_tips_where_the_closed_form_says(course, tan_limit):
    tall = RobotParams(com_height=0.05)
    Y = tall.width / 2 + tall.leg_length
    # Roll: the lone downhill-side foot unloads at tan(incline) = Y / h; pitch: the front outer foot at s / (2 h).
    limit = math.atan(Y / tall.com_height if tan_limit == "roll" else tall.hip_spacing / (2 * tall.com_height))
    surface = Surface(1.2, 100.0)  # friction enough that it would not slide first (atan 1.2 = 0.876 rad)
    assert limit < math.atan(1.2)
    for factor, tips in ((0.99, False), (1.01, True)):  # standing, heading along the course
        p = pack_params(tall, surface, Plane(limit * factor, course))
        assert (K.min_foot_load(p, K.LEGS, K.TRIPODS, 0.0) < 0) == tips
    assert simulate(tall, surface, incline=limit * 1.01, course=course).reason == "tips"
    # Walking, the crab into a cross-slope adds pitch to the roll, so the robot tips a little earlier than it
    # would standing; well below the limit it walks.
    assert simulate(tall, surface, incline=limit * 0.8, course=course).feasible


def test_walking_across_a_slope_crabs_into_it_and_costs_more_than_level_ground():
    level = simulate(slope=0.0)
    prev = level.cot_no_regen
    for incline in (0.1, 0.2, 0.3):
        right = simulate(incline=incline, course=math.pi / 2)  # uphill on the right: turn right, into the slope
        left = simulate(incline=incline, course=-math.pi / 2)
        assert right.feasible and left.feasible
        assert right.crab < 0 < left.crab
        assert right.cot_no_regen > prev  # the steeper the cross-slope, the dearer the traverse
        prev = right.cot_no_regen
        # Mirror images within the asymmetry of the LT-first gait (measured: < 0.2 % in COT, 1e-3 rad in crab).
        assert left.cot_no_regen == pytest.approx(right.cot_no_regen, rel=2e-3)
        assert left.crab == pytest.approx(-right.crab, abs=2e-3)
        # The course is held: no drift at steady state, and the energy balance still closes.
        assert abs(right.ledger[-2:, K.L_DRIFT].sum()) < 1e-3 * right.distance_m
        assert right.balance_error < 1e-3
        # Across a slope most of the sliding is across the course.
        assert right.sliding_lateral_j > right.sliding_along_j > 0


def test_walking_on_a_cross_slope_the_robot_stalls_before_it_slides():
    # At incline 0.44 rad on mu 0.5 the feet still hold a standing robot (tan 0.44 = 0.47 < 0.5) but walking
    # across needs more lateral friction than the feet can give while they sweep: it cannot hold its course.
    r = simulate(incline=0.44, course=math.pi / 2)
    assert not r.feasible and r.reason == "stalls"


@pytest.mark.parametrize("mu", [0.1, 0.5, 1.2])
def test_the_coulomb_shortcut_agrees_with_the_standing_simulation_outside_its_band(mu):
    # infeasible_reason simulates the standing tripod only within +-10 % of tan(incline) = mu; outside the band
    # the simulated test must give what the shortcut assumes.
    for factor, slides in ((0.85, False), (0.7, False), (1.15, True), (1.4, True)):
        incline = math.atan(mu * factor)
        if incline >= 1.5:
            continue
        for course in (0.0, 1.0, math.pi / 2, 2.5, math.pi):
            p = pack_params(RobotParams(), Surface(mu, 100.0), Plane(incline, course))
            assert K.slides(p, K.LEGS, K.TRIPODS, 200, 3.0) == slides, (mu, factor, course)


@pytest.mark.parametrize("course", [0.3, 1.571, 3.142, -2.0])
def test_a_course_is_an_angle_any_finite_value_wraps(course):
    for turns in (-2, 1, 3):
        assert Plane(0.2, course + turns * 2 * math.pi).course == pytest.approx(Plane(0.2, course).course, abs=1e-12)
    # typed 3.142 (a hair past pi) is straight down, mirrored: the same run as its image on the other side
    wrapped = simulate(RobotParams(), Surface(), incline=0.2, course=course + 2 * math.pi)
    assert wrapped.cot == pytest.approx(simulate(RobotParams(), Surface(), incline=0.2, course=course).cot, rel=1e-12)
    with pytest.raises(ParameterError, match="'course' must be finite"):
        Plane(0.2, math.inf)


TALL = RobotParams(com_height=0.05)
ROLL_LIMIT = math.atan((TALL.width / 2 + TALL.leg_length) / TALL.com_height)  # half the track / com height
PITCH_LIMIT = math.atan(TALL.hip_spacing / (2 * TALL.com_height))  # half the hip spacing (front to middle) / height


@pytest.mark.parametrize("course, limit, below", [(0.0, PITCH_LIMIT, 0.98), (math.pi / 2, ROLL_LIMIT, 0.95)])
def test_on_very_high_friction_a_tall_robot_tips_at_its_static_criterion(course, limit, below):
    # mu = 50: the feet neither slide nor let the robot drift, so the steady crab is small and the walking robot
    # tips where the standing one does: pitch straight up, roll straight across.
    surface = Surface(50.0, 100.0)
    walking = simulate(TALL, surface, incline=limit * below, course=course)
    assert walking.feasible and abs(walking.crab) < 0.05
    assert simulate(TALL, surface, incline=limit * 1.02, course=course).reason == "tips"


@pytest.mark.parametrize("course, incline", [(0.0, 0.40), (math.pi / 2, 0.70), (math.pi / 2, math.atan(0.3 * 1.02))])
def test_a_tall_robot_slides_before_it_tips_where_friction_gives_first(course, incline):
    # On mu 0.3 the feet give way at tan(incline) = 0.3 (0.29 rad), before the tall robot's pitch (0.38 rad) and
    # roll (0.675 rad) criteria: beyond both, and just beyond the friction limit (the simulated standing test), the
    # reason is that it slides (model ssl-5 said "tips" beyond a tip criterion, whatever the friction).
    assert PITCH_LIMIT < ROLL_LIMIT and math.atan(0.3) < PITCH_LIMIT
    r = simulate(TALL, Surface(0.3, 100.0), incline=incline, course=course)
    assert not r.feasible and r.reason == "slides"


def test_the_tip_check_is_at_the_heading_of_the_steady_state():
    # Across a slope on mu 0.5 the tall robot crabs into it; the crab turns its short pitch axis towards the fall
    # line, so at 0.42 rad the steady gait unloads a foot (it tips) although standing on its course it would not.
    surface = Surface(0.5, 100.0)
    walks = simulate(TALL, surface, incline=0.38, course=math.pi / 2)
    assert walks.feasible and walks.crab < -0.3
    tips = simulate(TALL, surface, incline=0.42, course=math.pi / 2)
    assert tips.reason == "tips" and tips.status == "tips" and tips.crab < -0.6
    p = pack_params(TALL, surface, Plane(0.42, math.pi / 2))
    assert K.min_foot_load(p, K.LEGS, K.TRIPODS, tips.crab) < 0 < K.min_foot_load(p, K.LEGS, K.TRIPODS, 0.0)


def test_the_default_robot_slides_off_a_steep_cross_slope_rather_than_tipping():
    # Model ssl-5 said "tips" from 1.061 rad on course pi/2 (its loads at the transient headings of a sliding
    # robot); the feet give way first, at tan(incline) = mu.
    for incline in (1.07, 1.2):
        assert simulate(incline=incline, course=math.pi / 2).reason == "slides"
