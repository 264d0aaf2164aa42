"""Compiled inner loop of the compliant-leg (SSL) model: one or a batch of runs from rest, with energy ledgers.

Private: :mod:`costmodel.compliant` validates input, packs parameters into the arrays below and calls these.
Every function here is plain Python compiled by numba; ``run_one.py_func`` is the same code interpreted, the
baseline that ``benchmarks/bench_sim.py`` measures against and that the tests cross-check.

Model (Sec. II of the paper; choices recorded in docs/model.md):

* Planar rigid body on an inclined plane, state (x, y, theta, vx, vy, omega) in the plane; world x points along
  the course (the direction the robot is to travel over the ground), y to its left. The plane rises at
  ``incline`` along the fall line, which makes the angle ``course`` with the travel direction (0 straight up,
  pi/2 level across with the uphill side on the right, pi straight down). Gravity's in-plane component
  m g sin(incline) acts down the fall line: -m g (sin(incline) cos(course), -sin(incline) sin(course)) in the
  world frame; the normal load is m g cos(incline).
* Normal loads per foot (docs/model.md): the tripod's three feet share m g cos(incline) so that, with the weight's
  in-plane component balanced by the feet's in-plane forces at the centre-of-mass height h below the body, the
  roll and pitch moments vanish: sum N = m g cos, sum x N = -h F_x, sum y N = -h F_y (body frame, mid-stance
  feet). With h = 0 (the paper's planar model) this is the paper's 1/4, 1/2, 1/4 split. A negative share means
  the robot tips; the loads are set at each touchdown for the heading of that step (a foot whose share would be
  negative carries none while the heading settles), and tipping is judged at the heading of the steady state.
* Stance feet are ground anchors A. Between the rigid leg tip P = hip + L0 e_l and A sit the leg's axial spring
  k_l, its hip spring k_r (a tangential stiffness k_r / L0^2 at the tip) and the surface's isotropic tangential
  spring k_s, in series (eq. 26). The series stiffness is diagonal in the leg frame (e_l along the leg, e_r
  across): k_a = 1 / (1/k_l + 1/k_s), k_b = 1 / (L0^2/k_r + 1/k_s). The force on the robot is
  f = k_a d_l e_l + k_b d_r e_r with d = A - P.
* Coulomb stick/slip (eq. 4) by an exact return mapping: if |f| > mu F_n the anchor moves by -gamma f/|f| so that
  |f| = mu F_n (solved by Newton on the convex secular equation); the sliding work is mu F_n gamma exactly.
* Moment on the body about the centre of mass, eq. (8), with the deformed leg vector (the leg's own deflection,
  not the surface's). The motor torque is its reaction, T_z = -(L_leg x f)_z; this is also the derivative of the
  elastic energy with respect to the leg angle, so the energy balance is exact in continuous time.
* Heading: free (eq. 8, the yaw integrates the legs' moment) or held by an ideal steering torque that does no
  work (yaw rate 0), the default: the free heading is unstable on slopes (docs/model.md, item 13). A held heading
  also holds the course: after each gait cycle the heading turns by minus the angle of that cycle's displacement
  to the course, so the robot crabs into a cross-slope until it drifts no more (the crab angle). Where that
  damped update fails near the traverse limit, a secant solver on the settled drift of blocks of cycles at a
  fixed heading takes over (:func:`run_one`; docs/model.md, item 17).
* Sliding work is split along the course and across it by the friction force's components: mu F_n s_x^2 / |s|
  and mu F_n s_y^2 / |s| (they add up to mu F_n |s|).
* Time integration: velocity Verlet with a fixed step, ``n_sub`` steps per tripod stance, the stance boundaries on
  the grid. At liftoff the elastic energy still stored is lost (Sec. V.A); new feet touch down unloaded.

References
----------
Zarrouk, D. and Fearing, R. S., "Cost of Locomotion of a Dynamic Hexapedal Robot", IEEE International Conference
on Robotics and Automation (ICRA), Karlsruhe, Germany, 2013, pp. 2548-2553 (equation and section numbers here
are the paper's).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

# Columns of the parameter array (one row per parameter set).
(
    P_MASS,
    P_INERTIA,
    P_KL,
    P_KR,
    P_L0,
    P_A0,
    P_ASTEP,
    P_WIDTH,
    P_FREQ,
    P_HIPSP,
    P_MU,
    P_KS,
    P_HOLD,
    P_SIN_ALONG,
    P_SIN_LAT,
    P_COS_INC,
    P_COMH,
    P_MOTOR,
    P_HEADING,
) = range(19)
N_PARAMS = 19
# P_HOLD: 1.0 = heading held by an ideal steering torque (no work) that also holds the course, 0.0 = free yaw
# (eq. 8). P_SIN_ALONG = sin(incline) cos(course), P_SIN_LAT = sin(incline) sin(course) (exactly 0 on the fall
# line), P_COS_INC = cos(incline); P_COMH: centre-of-mass height above the feet [m] (0: no load transfer).
# P_MOTOR: 1.0 = integrate the motor quantities (L_INPUT_POS_LEG, L_TAU2_LEG, L_TAU2_SHARED), 0.0 = skip them
# (NaN in the ledger): only benchmarks/bench_table.py's same-run baseline turns them off.
# P_HOLD = 2.0 holds the heading fixed at P_HEADING [rad] without correcting the course (the fixed-heading
# reference of the crab solver: compliant.simulate_fixed_heading); otherwise P_HEADING is unused (0).

# Columns of the per-step energy ledger. All energies in J for one step (one tripod stance).
(
    L_INPUT,  # motor work, sum over legs of the integral of T d(alpha), eq. (15)
    L_INPUT_POS,  # the same with negative instantaneous total motor power discarded (no regeneration)
    L_SLIDING,  # mu F_n times the slip of every foot, eq. (19)
    L_GRAVITY,  # m g sin(lambda) dx, eq. (18)
    L_KINETIC,  # change of kinetic energy (translation and yaw), eq. (21)
    L_ELASTIC,  # elastic energy still stored at liftoff, lost, eqs. (23)-(28)
    L_DISTANCE,  # forward (world x) displacement over the step [m]
    L_SPEED_END,  # world-x speed at the end of the step [m/s]
    L_YAW_END,  # body yaw at the end of the step [rad] (the crab angle when the course is held)
    L_DRIFT,  # lateral (world y) displacement over the step [m]
    L_SLIDING_LAT,  # the part of L_SLIDING done by the friction force's lateral (world y) component
    L_INPUT_POS_LEG,  # sum over the stance legs of the integral of max(T_i rate, 0) dt: one motor per leg, no regen
    L_TAU2_LEG,  # sum over the stance legs of the integral of T_i^2 dt [N^2 m^2 s] (one motor per leg)
    L_TAU2_SHARED,  # integral of (sum of the stance legs' T_i)^2 dt [N^2 m^2 s] (one motor for the tripod or robot)
) = range(14)
N_LEDGER = 14
# Motor groupings: a motor per leg sees its own torque T_i; a motor shared by the tripod and one shared by the whole
# robot see the same summed torque, because the swing legs are massless and carry none (L_INPUT_POS is what both
# pay without regeneration, L_TAU2_SHARED their torque squared). Every column is integrated by the trapezoid rule
# over the step's time steps, from the unloaded touchdown (T = 0) to liftoff, like L_INPUT.

# Exit status of a run. ST_TIPS: at the heading of the steady state a foot's normal load would be negative
# (model ssl-6: checked at the steady heading, not at the transient headings of the first cycles);
# ST_COURSE: the crab angle needed to hold the course passed MAX_CRAB (the robot cannot hold its course).
ST_CONVERGED, ST_CAP, ST_STALLED, ST_RUNAWAY, ST_TIPS, ST_COURSE = 0, 1, 2, 3, 4, 5
MAX_CRAB = 1.2  # rad (69 deg): beyond this the robot walks more sideways than along its course
CRAB_GAIN = 0.6  # share of a cycle's drift angle the heading turns by: a damped fixed-point iteration (a full
# turn overshoots in the first cycles from rest, where the robot drifts more than it will at steady state)
MAX_TURN = 0.1  # rad: the most the heading turns in one cycle (from rest the first cycles drift widely)
SETTLING_CYCLES = 10  # on a cross-slope, a stall is judged only once the crab has settled or after this many
# The secant crab solver (model ssl-6), run only where the per-cycle update above fails on a cross-slope (ST_COURSE,
# ST_CAP, or stalled with the heading past the uphill fall line: run_one): the heading is held fixed for a block
# of cycles until the sideways drift settles, then moved by a secant step on the settled drift angle against the
# heading (docs/model.md, item 17).
BLOCK_MIN = 4  # cycles per block at least
BLOCK_MAX = 16  # cycles per block at most
BLOCK_SETTLED = 0.05  # a block ends when its settled drift angle (Aitken's estimate from the last three cycles)
# changes by at most this share of itself (+ BLOCK_ABS) from one cycle to the next
AITKEN_MAX_RATIO = 0.97  # the extrapolation only for a drift that decays monotonically, by this ratio at most
BLOCK_ABS = 2e-5  # rad
SECANT_MAX_STEP = 0.3  # rad: the most one secant step turns the heading
SECANT_SLOPE_MIN = 0.05  # a secant slope below this (or of the wrong sign) falls back to a unit slope
SOLVER_CYCLE, SOLVER_SECANT, SOLVER_FIXED = 0, 1, 2

# Columns of the optional per-time-step trace (single runs, for figures).
T_TIME, T_X, T_Y, T_YAW, T_VX, T_VY, T_OMEGA, T_POWER, T_U_LEG, T_U_SURF = range(10)
T_TORQUE0 = 10  # 6 columns: motor torque of legs 1..6 in the alpha sense [N m] (0 in swing)
T_ANCHOR_X0 = 16  # 6 columns: anchor x of legs 1..6 [m] (NaN in swing)
T_ANCHOR_Y0 = 22  # 6 columns: anchor y of legs 1..6 [m] (NaN in swing)
N_TRACE = 28

# The one leg table. Rows: legs 1..6 (index 0..5). Columns: hip x in units of hip_spacing, hip y in units of
# width/2, side (+1 left, -1 right), tripod (0 = LT, 1 = RT), share of the tripod's normal load.
LEGS = np.array(
    [
        [+1.0, +1.0, +1.0, 0.0, 0.25],  # 1 left front   (LT)
        [+1.0, -1.0, -1.0, 1.0, 0.25],  # 2 right front  (RT)
        [0.0, +1.0, +1.0, 1.0, 0.50],  # 3 left middle  (RT, alone on its side: double load)
        [0.0, -1.0, -1.0, 0.0, 0.50],  # 4 right middle (LT, alone on its side: double load)
        [-1.0, +1.0, +1.0, 0.0, 0.25],  # 5 left back    (LT)
        [-1.0, -1.0, -1.0, 1.0, 0.25],  # 6 right back   (RT)
    ]
)
TRIPODS = np.array([[0, 3, 4], [1, 2, 5]], dtype=np.int64)  # leg indices of LT and RT

G = 9.81


@njit(cache=True)
def _return_map(fl, fr, ka, kb, fmax):
    """Project a trial force (fl, fr) in the leg frame back onto the friction circle |f| = fmax.

    Solves the secular equation 1 / |(I + c K)^-1 f_trial| = 1 / fmax for c >= 0 by Newton's method. In this
    form the equation is exactly linear in c for an isotropic spring, and nearly so otherwise: a few
    iterations from the isotropic estimate. Returns the projected (fl, fr), rescaled onto the circle.
    """
    norm = math.sqrt(fl * fl + fr * fr)
    if norm <= fmax:
        return fl, fr
    if fmax <= 0.0:
        return 0.0, 0.0
    kmax = ka if ka > kb else kb
    c = (norm / fmax - 1.0) / kmax  # exact for an isotropic spring, a lower bound otherwise
    for _ in range(60):
        a = fl / (1.0 + c * ka)
        b = fr / (1.0 + c * kb)
        h = math.sqrt(a * a + b * b)
        if abs(h - fmax) <= 1e-13 * fmax:
            break
        # dh/dc = -(a^2 ka / (1 + c ka) + b^2 kb / (1 + c kb)) / h;  d(1/h)/dc = -dh/dc / h^2
        dinv = (a * a * ka / (1.0 + c * ka) + b * b * kb / (1.0 + c * kb)) / (h * h * h)
        c -= (1.0 / h - 1.0 / fmax) / dinv
        if c < 0.0:
            c = 0.0
    a = fl / (1.0 + c * ka)
    b = fr / (1.0 + c * kb)
    # Remove the last rounding so the force sits on the circle to machine precision.
    s = fmax / math.sqrt(a * a + b * b)
    return a * s, b * s


@njit(cache=True)
def _leg_constants(p, legs):
    """Per-run constants: hip positions in the body frame and friction limits of the six legs (6 x 3); the
    limits are those of the paper's load split, replaced at each touchdown by :func:`_set_loads`."""
    out = np.empty((6, 3))
    n_total = p[P_MASS] * G * p[P_COS_INC]
    for i in range(6):
        out[i, 0] = legs[i, 0] * p[P_HIPSP]
        out[i, 1] = legs[i, 1] * 0.5 * p[P_WIDTH]
        out[i, 2] = p[P_MU] * n_total * legs[i, 4]
    return out


@njit(cache=True)
def tripod_loads(p, legs, tripod, th, out):
    """Normal loads of one tripod's feet [N] for heading ``th`` (into ``out``, 3 values, the tripod's order).

    Solves sum N = m g cos(incline), sum x N = -h F_x, sum y N = -h F_y for the mid-stance feet (hip + L0 across),
    F the in-plane force the feet must give to balance gravity's in-plane component, in the body frame. With
    h = 0 it returns the paper's shares exactly. Returns the smallest load (< 0: the robot tips).
    """
    m = p[P_MASS]
    n_total = m * G * p[P_COS_INC]
    h = p[P_COMH]
    if h == 0.0:
        low = n_total
        for j in range(3):
            out[j] = n_total * legs[tripod[j], 4]
            if out[j] < low:
                low = out[j]
        return low
    # The feet hold the robot against gravity: F = -(gravity in the plane) = m g (sa, -sl) in the world frame.
    fx_w = m * G * p[P_SIN_ALONG]
    fy_w = -m * G * p[P_SIN_LAT]
    c = math.cos(th)
    s = math.sin(th)
    fbx = c * fx_w + s * fy_w
    fby = -s * fx_w + c * fy_w
    # 3 x 3 system [1 1 1; x; y] N = [n_total, -h fbx, -h fby] by Cramer's rule.
    x0 = legs[tripod[0], 0] * p[P_HIPSP]
    x1 = legs[tripod[1], 0] * p[P_HIPSP]
    x2 = legs[tripod[2], 0] * p[P_HIPSP]
    y0 = legs[tripod[0], 1] * 0.5 * p[P_WIDTH] + legs[tripod[0], 2] * p[P_L0]
    y1 = legs[tripod[1], 1] * 0.5 * p[P_WIDTH] + legs[tripod[1], 2] * p[P_L0]
    y2 = legs[tripod[2], 1] * 0.5 * p[P_WIDTH] + legs[tripod[2], 2] * p[P_L0]
    bx = -h * fbx
    by = -h * fby
    det = (x1 * y2 - x2 * y1) - (x0 * y2 - x2 * y0) + (x0 * y1 - x1 * y0)
    out[0] = (n_total * (x1 * y2 - x2 * y1) - (bx * y2 - x2 * by) + (bx * y1 - x1 * by)) / det
    out[1] = ((bx * y2 - x2 * by) - n_total * (x0 * y2 - x2 * y0) + (x0 * by - bx * y0)) / det
    out[2] = n_total - out[0] - out[1]
    low = out[0]
    if out[1] < low:
        low = out[1]
    if out[2] < low:
        low = out[2]
    return low


@njit(cache=True)
def min_foot_load(p, legs, tripods, th):
    """The smallest normal load of any foot of either tripod at heading ``th`` [N] (< 0: the robot tips)."""
    loads = np.empty(3)
    low = tripod_loads(p, legs, tripods[0], th, loads)
    other = tripod_loads(p, legs, tripods[1], th, loads)
    return low if low < other else other


@njit(cache=True)
def _set_loads(p, legs, lc, tripod, th):
    """Friction limits mu N of the tripod's feet for heading ``th`` (into ``lc[:, 2]``); returns the least load."""
    loads = np.empty(3)
    low = tripod_loads(p, legs, tripod, th, loads)
    for j in range(3):
        lc[tripod[j], 2] = p[P_MU] * max(loads[j], 0.0)
    return low


@njit(cache=True)
def _tripod_forces(p, legs, lc, tripod, alpha, x, y, th, ax, ay, trace_row, record, motor):
    """Forces of one stance tripod on the body at a given state; updates the anchors (stick/slip) in place.

    ``lc`` is :func:`_leg_constants`. Returns (Fx, Fy, Mz, motor_power, slip_work, slip_work_lateral, U_leg,
    U_surf, positive_leg_power, torque_sq, torque_sum): with ``motor``, the sum over the three legs of
    max(T_i rate, 0) [W], of T_i^2 [N^2 m^2] and of T_i [N m] (else zeros); writes torques and anchors to
    trace_row when record.
    """
    kl = p[P_KL]
    kr = p[P_KR]
    L0 = p[P_L0]
    ks = p[P_KS]
    ka = 1.0 / (1.0 / kl + 1.0 / ks)
    kb = 1.0 / (L0 * L0 / kr + 1.0 / ks)
    rate = 2.0 * p[P_FREQ] * p[P_ASTEP]
    c = math.cos(th)
    s = math.sin(th)
    sa = math.sin(alpha)
    ca = math.cos(alpha)
    fx_sum = 0.0
    fy_sum = 0.0
    mz_sum = 0.0
    power = 0.0
    slip_work = 0.0
    slip_lat = 0.0
    u_leg = 0.0
    u_surf = 0.0
    pos_power = 0.0
    tau2 = 0.0
    tau_sum = 0.0
    for j in range(3):
        i = tripod[j]
        side = legs[i, 2]
        fmax = lc[i, 2]
        # Hip in the body and world frames.
        hbx = lc[i, 0]
        hby = lc[i, 1]
        rhx = c * hbx - s * hby
        rhy = s * hbx + c * hby
        # Leg direction: body frame (-sin a, side cos a), rotated to the world.
        ebx = -sa
        eby = side * ca
        elx = c * ebx - s * eby
        ely = s * ebx + c * eby
        erx = -ely
        ery = elx
        # Rigid tip and spring deflection d = A - P.
        px = x + rhx + L0 * elx
        py = y + rhy + L0 * ely
        dx = ax[j] - px
        dy = ay[j] - py
        fl = ka * (dx * elx + dy * ely)
        fr = kb * (dx * erx + dy * ery)
        fl_new, fr_new = _return_map(fl, fr, ka, kb, fmax)
        if fl_new != fl or fr_new != fr:
            nax = px + (fl_new / ka) * elx + (fr_new / kb) * erx
            nay = py + (fl_new / ka) * ely + (fr_new / kb) * ery
            sx = nax - ax[j]
            sy = nay - ay[j]
            slip = math.sqrt(sx * sx + sy * sy)
            slip_work += fmax * slip
            if slip > 0.0:
                slip_lat += fmax * sy * sy / slip
            ax[j] = nax
            ay[j] = nay
            fl = fl_new
            fr = fr_new
        fx = fl * elx + fr * erx
        fy = fl * ely + fr * ery
        # Deformed leg vector: L0 plus the leg's own axial and hip-spring deflection.
        llen = L0 + fl / kl
        lt = L0 * L0 * fr / kr
        lx = llen * elx + lt * erx
        ly = llen * ely + lt * ery
        cross = lx * fy - ly * fx  # (L_leg x f)_z
        mz_sum += (rhx + lx) * fy - (rhy + ly) * fx  # eq. (8)
        torque = -side * cross  # motor torque in the alpha sense, eq. (16) with the moment arm
        leg_power = torque * rate
        power += leg_power
        if motor:
            if leg_power > 0.0:
                pos_power += leg_power
            tau2 += torque * torque
            tau_sum += torque
        fx_sum += fx
        fy_sum += fy
        u_leg += 0.5 * (fl * fl / kl + fr * fr * L0 * L0 / kr)
        u_surf += 0.5 * (fl * fl + fr * fr) / ks
        if record:
            trace_row[T_TORQUE0 + i] = torque
            trace_row[T_ANCHOR_X0 + i] = ax[j]
            trace_row[T_ANCHOR_Y0 + i] = ay[j]
    return fx_sum, fy_sum, mz_sum, power, slip_work, slip_lat, u_leg, u_surf, pos_power, tau2, tau_sum


@njit(cache=True)
def _touchdown(p, legs, tripod, x, y, th, ax, ay):
    """Place the tripod's feet, unloaded, at their rigid tips for alpha = alpha_0."""
    c = math.cos(th)
    s = math.sin(th)
    a0 = p[P_A0]
    for j in range(3):
        i = tripod[j]
        side = legs[i, 2]
        hbx = legs[i, 0] * p[P_HIPSP]
        hby = legs[i, 1] * 0.5 * p[P_WIDTH]
        tbx = hbx - p[P_L0] * math.sin(a0)
        tby = hby + side * p[P_L0] * math.cos(a0)
        ax[j] = x + c * tbx - s * tby
        ay[j] = y + s * tbx + c * tby


@njit(cache=True, nogil=True)
def run_one(p, legs, tripods, n_sub, min_cycles, max_cycles, tol, runaway, ledger, trace):
    """Run one parameter set from rest until steady state; fill ``ledger`` (steps x N_LEDGER).

    Steady state: the cycle-mean forward speed changes by <= tol (relative) between cycles, after at least
    ``min_cycles``, and (holding a course) the cycle's drift angle is at most tol. Stops early when two successive
    cycle means are <= 0 (stalled: cannot advance) or one exceeds ``runaway`` [m/s] (cannot hold its line downhill;
    sliding back that fast counts as stalled).
    ``trace`` (rows x N_TRACE) is filled while it has rows (pass a 0-row array for none). Returns (number of steps
    run, status, trace rows written).

    Holding a course, the heading is first corrected after every cycle (damped fixed point, :data:`CRAB_GAIN`);
    where that walks past :data:`MAX_CRAB` (ST_COURSE: near the traverse limit it follows the slowly settling
    drift of the first cycles), settles on no heading within the cycle cap (ST_CAP: it oscillates) or stalls with
    the heading turned past the uphill fall line, the run is repeated from rest with the secant solver on settled
    blocks of cycles.
    A run the per-cycle update settles is therefore the same bits as in model ssl-5.
    """
    mode = SOLVER_FIXED if p[P_HOLD] == 2.0 else SOLVER_CYCLE
    n, status, k = _walk(p, legs, tripods, n_sub, min_cycles, max_cycles, tol, runaway, ledger, trace, mode)
    # Beyond tan(incline) = mu no heading gives a steady state (the feet's mean friction, at most mu m g cos(incline),
    # cannot balance the weight's pull): no retry there.
    grippy = math.hypot(p[P_SIN_ALONG], p[P_SIN_LAT]) <= p[P_MU] * p[P_COS_INC]
    if mode == SOLVER_CYCLE and p[P_HOLD] != 0.0 and p[P_SIN_LAT] != 0.0 and grippy:
        retry = status == ST_COURSE or status == ST_CAP
        if status == ST_STALLED and n > 0:
            # Stalled with the heading turned past the uphill fall line (at -c' from the course): the update
            # overshot while the drift settled, and a heading between the course and the fall line may walk.
            th = ledger[n - 1, L_YAW_END]
            uphill = -math.atan2(p[P_SIN_LAT], p[P_SIN_ALONG])
            retry = th * uphill > 0.0 and abs(th) > abs(uphill)
        if retry:
            n, status, k = _walk(
                p, legs, tripods, n_sub, min_cycles, max_cycles, tol, runaway, ledger, trace, SOLVER_SECANT
            )
    return n, status, k


@njit(cache=True, nogil=True)
def _walk(p, legs, tripods, n_sub, min_cycles, max_cycles, tol, runaway, ledger, trace, solver):
    """One run from rest (:func:`run_one`) with the crab solver ``solver`` (SOLVER_*)."""
    m = p[P_MASS]
    inertia = p[P_INERTIA]
    freq = p[P_FREQ]
    rate = 2.0 * freq * p[P_ASTEP]
    t_step = 0.5 / freq
    dt = t_step / n_sub
    g_x = -m * G * p[P_SIN_ALONG]
    g_y = m * G * p[P_SIN_LAT]
    hold = p[P_HOLD] != 0.0
    correct = hold and solver != SOLVER_FIXED and g_y != 0.0  # hold the course: the crab solver turns the heading
    uphill = -math.atan2(p[P_SIN_LAT], p[P_SIN_ALONG])  # the heading up the fall line, from the course (in the plane)
    motor = p[P_MOTOR] != 0.0
    x = 0.0
    y = 0.0
    th = p[P_HEADING] if solver == SOLVER_FIXED else 0.0
    vx = 0.0
    vy = 0.0
    om = 0.0
    ax = np.zeros(3)
    ay = np.zeros(3)
    lc = _leg_constants(p, legs)
    row = np.zeros(N_TRACE)
    n_trace = trace.shape[0]
    k_trace = 0
    max_steps = 2 * max_cycles
    status = ST_CAP
    prev_cycle_speed = 0.0
    n_nonpos = 0
    steps_done = 0
    drift = 0.0
    # The secant solver's state: the block's cycles, the last cycle's drift angle, the previous block's end.
    block = 0
    last_drift = math.nan
    drift_2 = math.nan
    last_settled = math.nan
    prev_th = math.nan
    prev_drift = math.nan
    for step in range(max_steps):
        tripod = tripods[step % 2]
        # Loads for this step's heading; a foot whose share would be negative carries none (while the heading
        # settles it may pass through headings that would tip; the tip check is at the steady heading).
        _set_loads(p, legs, lc, tripod, th)
        _touchdown(p, legs, tripod, x, y, th, ax, ay)
        # Unloaded at touchdown: only gravity acts.
        fx = 0.0
        fy = 0.0
        mz = 0.0
        power = 0.0
        acc_x = g_x / m
        acc_y = g_y / m
        acc_th = 0.0
        x0 = x
        y0 = y
        ke0 = 0.5 * m * (vx * vx + vy * vy) + 0.5 * inertia * om * om
        w_in = 0.0
        w_pos = 0.0
        w_slide = 0.0
        w_slide_lat = 0.0
        u_leg = 0.0
        u_surf = 0.0
        # The motor quantities (P_MOTOR): their integrands at the previous time step (0 at the unloaded touchdown).
        pos_leg = 0.0
        tau2 = 0.0
        tau_sum = 0.0
        w_pos_leg = 0.0
        tau2_leg = 0.0
        tau2_shared = 0.0
        for k in range(n_sub):
            # Velocity Verlet: positions, then forces at the new positions, then velocities.
            x += vx * dt + 0.5 * acc_x * dt * dt
            y += vy * dt + 0.5 * acc_y * dt * dt
            th += om * dt + 0.5 * acc_th * dt * dt
            alpha = p[P_A0] + rate * (k + 1) * dt
            record = k_trace < n_trace
            if record:
                for q in range(6):
                    row[T_TORQUE0 + q] = 0.0
                    row[T_ANCHOR_X0 + q] = np.nan
                    row[T_ANCHOR_Y0 + q] = np.nan
            fx, fy, mz, new_power, slip, slip_lat, u_leg, u_surf, new_pos_leg, new_tau2, new_tau_sum = _tripod_forces(
                p, legs, lc, tripod, alpha, x, y, th, ax, ay, row, record, motor
            )
            w_slide += slip
            w_slide_lat += slip_lat
            w_in += 0.5 * (power + new_power) * dt
            w_pos += 0.5 * (max(power, 0.0) + max(new_power, 0.0)) * dt
            power = new_power
            if motor:
                w_pos_leg += 0.5 * (pos_leg + new_pos_leg) * dt
                tau2_leg += 0.5 * (tau2 + new_tau2) * dt
                tau2_shared += 0.5 * (tau_sum * tau_sum + new_tau_sum * new_tau_sum) * dt
                pos_leg = new_pos_leg
                tau2 = new_tau2
                tau_sum = new_tau_sum
            new_ax = (fx + g_x) / m
            new_ay = (fy + g_y) / m
            new_ath = 0.0 if hold else mz / inertia
            vx += 0.5 * (acc_x + new_ax) * dt
            vy += 0.5 * (acc_y + new_ay) * dt
            om += 0.5 * (acc_th + new_ath) * dt
            acc_x = new_ax
            acc_y = new_ay
            acc_th = new_ath
            if record:
                row[T_TIME] = step * t_step + (k + 1) * dt
                row[T_X] = x
                row[T_Y] = y
                row[T_YAW] = th
                row[T_VX] = vx
                row[T_VY] = vy
                row[T_OMEGA] = om
                row[T_POWER] = power
                row[T_U_LEG] = u_leg
                row[T_U_SURF] = u_surf
                for q in range(N_TRACE):
                    trace[k_trace, q] = row[q]
                k_trace += 1
        ke1 = 0.5 * m * (vx * vx + vy * vy) + 0.5 * inertia * om * om
        ledger[step, L_INPUT] = w_in
        ledger[step, L_INPUT_POS] = w_pos
        ledger[step, L_SLIDING] = w_slide
        ledger[step, L_GRAVITY] = -g_x * (x - x0) - g_y * (y - y0)
        ledger[step, L_KINETIC] = ke1 - ke0
        ledger[step, L_ELASTIC] = u_leg + u_surf  # lost at liftoff
        ledger[step, L_DISTANCE] = x - x0
        ledger[step, L_SPEED_END] = vx
        ledger[step, L_YAW_END] = th
        ledger[step, L_DRIFT] = y - y0
        ledger[step, L_SLIDING_LAT] = w_slide_lat
        if motor:
            ledger[step, L_INPUT_POS_LEG] = w_pos_leg
            ledger[step, L_TAU2_LEG] = tau2_leg
            ledger[step, L_TAU2_SHARED] = tau2_shared
        else:
            ledger[step, L_INPUT_POS_LEG] = np.nan
            ledger[step, L_TAU2_LEG] = np.nan
            ledger[step, L_TAU2_SHARED] = np.nan
        steps_done = step + 1
        if step % 2 == 1:
            cycle_dx = ledger[step, L_DISTANCE] + ledger[step - 1, L_DISTANCE]
            cycle_dy = ledger[step, L_DRIFT] + ledger[step - 1, L_DRIFT]
            cycle_speed = cycle_dx * freq
            # Hold the course: turn the held heading by minus the cycle's drift angle. On the fall line with the
            # paper's symmetric gait there is none to speak of, and none is corrected (g_y == 0: today's model).
            if solver == SOLVER_FIXED:
                drift = math.atan2(cycle_dy, cycle_dx) if cycle_dx > 0.0 else 0.0
            else:
                drift = math.atan2(cycle_dy, cycle_dx) if (correct and cycle_dx > 0.0) else 0.0
            if solver == SOLVER_CYCLE:
                turn = CRAB_GAIN * drift
                if turn > MAX_TURN:
                    turn = MAX_TURN
                elif turn < -MAX_TURN:
                    turn = -MAX_TURN
                th -= turn
            elif solver == SOLVER_SECANT and correct:
                # Hold the heading for a block of cycles; the drift settles towards its steady value like a
                # geometric series, whose limit Aitken's delta-squared extrapolation estimates from three cycles.
                block += 1
                settled_drift = drift
                if block >= 3:
                    d1 = last_drift - drift_2
                    d2 = drift - last_drift
                    if d1 != 0.0 and 0.0 < d2 / d1 < AITKEN_MAX_RATIO:
                        settled_drift = drift - d2 * d2 / (d2 - d1)
                block_settled = block >= BLOCK_MIN and (
                    abs(settled_drift - last_settled) <= BLOCK_SETTLED * abs(settled_drift) + BLOCK_ABS
                )
                drift_2 = last_drift
                last_drift = drift
                last_settled = settled_drift
                if cycle_dx > 0.0 and abs(drift) > tol and (block_settled or block >= BLOCK_MAX):
                    slope = (settled_drift - prev_drift) / (th - prev_th) if th != prev_th else math.nan
                    if not (slope >= SECANT_SLOPE_MIN):  # also NaN: the first block, or a flat or reversed drift
                        slope = 1.0
                    turn = settled_drift / slope
                    if turn > SECANT_MAX_STEP:
                        turn = SECANT_MAX_STEP
                    elif turn < -SECANT_MAX_STEP:
                        turn = -SECANT_MAX_STEP
                    prev_th = th
                    prev_drift = settled_drift
                    # Never past the uphill fall line (there the robot no longer advances on its course): halve
                    # the way to it instead.
                    if (th - turn - uphill) * (th - uphill) < 0.0:
                        th = 0.5 * (th + uphill)
                    else:
                        th -= turn
                    block = 0
                    last_drift = math.nan
                    last_settled = math.nan
            if abs(th) > MAX_CRAB:
                status = ST_COURSE
                break
            n_cycles = (step + 1) // 2
            if cycle_speed > runaway or not math.isfinite(cycle_speed):
                status = ST_RUNAWAY
                break
            if cycle_speed < -runaway:
                status = ST_STALLED
                break
            settled = g_y == 0.0 or n_cycles >= SETTLING_CYCLES or (cycle_dx > 0.0 and abs(drift) < 0.01)
            if solver == SOLVER_FIXED:
                settled = True
            if cycle_speed <= 0.0 and settled:
                n_nonpos += 1
                if n_nonpos >= 2:
                    status = ST_STALLED
                    break
            else:
                n_nonpos = 0
            if n_cycles >= min_cycles and cycle_speed > 0.0:
                steady = abs(cycle_speed - prev_cycle_speed) <= tol * abs(cycle_speed)
                if solver == SOLVER_FIXED:
                    # The fixed-heading reference: steady speed and a steady drift angle (reported, not zeroed).
                    steady = steady and abs(drift - last_drift) <= tol
                    last_drift = drift
                if steady and (solver == SOLVER_FIXED or abs(drift) <= tol):
                    # The tip check at the heading the robot holds in the steady state.
                    status = ST_TIPS if min_foot_load(p, legs, tripods, th) < 0.0 else ST_CONVERGED
                    break
            elif solver == SOLVER_FIXED:
                last_drift = drift
            prev_cycle_speed = cycle_speed
    return steps_done, status, k_trace


@njit(cache=True, nogil=True)
def run_batch_serial(params, legs, tripods, n_sub, min_cycles, max_cycles, tol, runaway, ledgers, steps, status):
    """``run_one`` for every row of ``params`` on the calling thread, without the GIL (for thread pools)."""
    for r in range(params.shape[0]):
        _run_row(r, params, legs, tripods, n_sub, min_cycles, max_cycles, tol, runaway, ledgers, steps, status)


@njit(cache=True, parallel=True)
def run_batch(params, legs, tripods, n_sub, min_cycles, max_cycles, tol, runaway, ledgers, steps, status):
    """``run_one`` for every row of ``params`` (threads over rows); fills ledgers, steps and status."""
    for r in prange(params.shape[0]):
        _run_row(r, params, legs, tripods, n_sub, min_cycles, max_cycles, tol, runaway, ledgers, steps, status)


@njit(cache=True, nogil=True)
def _run_row(r, params, legs, tripods, n_sub, min_cycles, max_cycles, tol, runaway, ledgers, steps, status):
    """Row ``r`` of a batch: its steady-state run, without a trace, into ``ledgers[r]``, ``steps[r]``, ``status[r]``."""
    n, st, _ = run_one(
        params[r], legs, tripods, n_sub, min_cycles, max_cycles, tol, runaway, ledgers[r], np.zeros((0, N_TRACE))
    )
    steps[r] = n
    status[r] = st


@njit(cache=True, nogil=True)
def slides(p, legs, tripods, n_sub, seconds):
    """Whether the feet cannot hold the robot on the plane: a tripod stands still at mid-stance (no leg motion)
    from rest for ``seconds``; the robot slides when, in the second half of that time, it moves down the fall line
    by more than five times the largest elastic excursion its springs allow. Below the friction limit the springs
    load up (slipping at most during the first swings of the undamped stance, which shed energy) and the feet then
    stick; above it they slip for good and the robot accelerates, a = g (sin - mu cos) at least.
    """
    m = p[P_MASS]
    g_x = -m * G * p[P_SIN_ALONG]
    g_y = m * G * p[P_SIN_LAT]
    lc = _leg_constants(p, legs)
    tripod = tripods[0]
    _set_loads(p, legs, lc, tripod, 0.0)
    ax = np.zeros(3)
    ay = np.zeros(3)
    x = 0.0
    y = 0.0
    vx = 0.0
    vy = 0.0
    alpha = 0.0  # mid-stance; the tripod stands on springs at rest, with no leg motion
    q = p.copy()
    q[P_A0] = 0.0
    _touchdown(q, legs, tripod, x, y, 0.0, ax, ay)
    dt = 0.5 / p[P_FREQ] / n_sub
    n = int(seconds / dt) + 1
    row = np.zeros(N_TRACE)
    acc_x = g_x / m
    acc_y = g_y / m
    down_x = -p[P_SIN_ALONG]  # down the fall line, in the world frame (|down| = sin(incline))
    down_y = p[P_SIN_LAT]
    late_from = n // 2
    x_late = 0.0
    y_late = 0.0
    # The largest elastic excursion the stance can show without slipping: the whole in-plane load on the softest
    # spring, twice (the overshoot of an undamped start from rest).
    kl = p[P_KL]
    ks = p[P_KS]
    ka = 1.0 / (1.0 / kl + 1.0 / ks)
    kb = 1.0 / (p[P_L0] * p[P_L0] / p[P_KR] + 1.0 / ks)
    k_soft = ka if ka < kb else kb
    excursion = 2.0 * m * G * math.sqrt(p[P_SIN_ALONG] ** 2 + p[P_SIN_LAT] ** 2) / k_soft
    for k in range(n):
        x += vx * dt + 0.5 * acc_x * dt * dt
        y += vy * dt + 0.5 * acc_y * dt * dt
        fx, fy, _, _, slip, _, _, _, _, _, _ = _tripod_forces(
            q, legs, lc, tripod, alpha, x, y, 0.0, ax, ay, row, False, False
        )
        new_ax = (fx + g_x) / m
        new_ay = (fy + g_y) / m
        vx += 0.5 * (acc_x + new_ax) * dt
        vy += 0.5 * (acc_y + new_ay) * dt
        acc_x = new_ax
        acc_y = new_ay
        if k == late_from:
            x_late = x
            y_late = y
    sin_inc = math.sqrt(down_x * down_x + down_y * down_y)
    if sin_inc == 0.0:
        return False
    moved = ((x - x_late) * down_x + (y - y_late) * down_y) / sin_inc  # down the fall line, second half
    return moved > 5.0 * excursion
