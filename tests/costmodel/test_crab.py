"""The crab solver near the traverse limit (issue 26): in the stiff limit the compliant model's steady heading
against fixed-heading runs, and its climb and traverse limits against the rigid-leg closed form on every uphill
course."""

import math

import pytest

from hexcot.costmodel import RobotParams, Surface, simulate
from hexcot.costmodel import _kernels as K
from hexcot.costmodel.compliant import SimOptions, simulate_fixed_heading
from hexcot.costmodel.params import PAPER_MODE

PAPER = RobotParams(**PAPER_MODE)
STIFF_ROBOT, STIFF_SURFACE = PAPER.stiffened(1000.0), Surface(0.5, 1e5)
STIFF_OPTIONS = SimOptions(n_sub=6000)
# Rigid legs stalling with the body at rest: each foot slips along its sweep, so the tripod's friction points along
# the heading with the mean of cos(alpha) over the stance, mu m g cos(incline) sinc(alpha_step / 2); it balances
# the weight only with the heading up the fall line, the limit of every course the robot can walk up or across.
CLIMB_LIMIT = math.atan(STIFF_SURFACE.mu * math.sin(PAPER.alpha_step / 2) / (PAPER.alpha_step / 2))


def stiff(incline, course):
    return simulate(STIFF_ROBOT, STIFF_SURFACE, incline=incline, course=course, options=STIFF_OPTIONS)


def fixed(incline, heading, course=math.pi / 2):
    return simulate_fixed_heading(
        STIFF_ROBOT, STIFF_SURFACE, incline=incline, course=course, heading=heading, options=STIFF_OPTIONS
    )


def test_the_solver_finds_the_steady_heading_at_incline_0_44_across():
    # Model ssl-5's per-cycle update walked past this heading to MAX_CRAB ("cannot hold the course").
    r = stiff(0.44, math.pi / 2)
    assert r.feasible and r.crab == pytest.approx(-0.631, abs=0.005) and r.cot == pytest.approx(0.3145, rel=2e-3)
    # The fixed-heading runs bracket it: drifting to the left (uphill side) of the course on the near side of the
    # heading, to the right beyond it; at the solver's heading the drift is nil and the COT the same (the drift at a
    # fixed heading changes by 0.38 per rad of heading here).
    left, right = fixed(0.44, r.crab + 0.02)[1], fixed(0.44, r.crab - 0.02)[1]
    assert left > 0 > right
    at, drift = fixed(0.44, r.crab)
    assert abs(drift) < 1e-3 and at.cot == pytest.approx(r.cot, rel=1e-3)  # 2.6e-4 rad: 7e-4 rad of heading
    assert at.speed_mps == pytest.approx(r.speed_mps, rel=1e-3)


def test_the_traverse_limit_is_where_the_fixed_heading_steady_state_ends():
    # A steady heading within MAX_CRAB exists at 0.445 rad (the drift changes sign between 1.1 and 1.2 rad of crab),
    # and none 0.002 rad higher (at MAX_CRAB the robot still drifts uphill of its course): the solver agrees.
    assert fixed(0.445, -1.1)[1] > 0 > fixed(0.445, -K.MAX_CRAB)[1]
    r = stiff(0.445, math.pi / 2)
    assert r.feasible and -K.MAX_CRAB < r.crab < -1.1
    assert fixed(0.447, -K.MAX_CRAB)[1] > 0
    assert not stiff(0.447, math.pi / 2).feasible


@pytest.mark.parametrize("eighths", [0, 1, 2, 3, 4])
def test_stiff_limit_climb_and_traverse_limits_are_the_closed_form_on_every_uphill_course(eighths):
    # Measured by bisection: 0.4452-0.4454 rad on the five courses, the closed form 0.44546 rad.
    course = eighths * math.pi / 8
    assert stiff(CLIMB_LIMIT - 0.0015, course).feasible
    beyond = stiff(CLIMB_LIMIT + 0.0015, course)
    assert not beyond.feasible and beyond.reason == "stalls"
