"""One shock event: design + pulse + friction -> outcome, event times, bounce, trajectory."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pandas is imported only when a trajectory is asked for
    import pandas as pd

from ..design import LumpedParameters, SensorDesign
from ..pulses import G, Pulse, half_sine
from . import field as F
from . import kernel as K
from . import one_dof_full as O

__all__ = ["Tolerances", "SimulationResult", "simulate", "MODELS", "CRITERIA", "DEFAULT_CRITERION",
           "resolve_criterion", "parameter_vector", "FULL_MODELS"]

#: model name -> kernel code. "1dof" is the printed A.2.2 force (factor 2 in F and in 2F/M);
#: "1dof-single" carries the single factor of Eq 4.13.
MODELS = {"2dof": F.MODEL_2DOF, "1dof": F.MODEL_1DOF_THESIS, "1dof-single": F.MODEL_1DOF_SINGLE}

#: latch criterion -> kernel code.
#: "full" (the default): the whole event is integrated (reversal, stick-slip of mass and latch,
#: separation, renewed contact, the free vibration after the pulse) until the mass latches or
#: the kernel proves it cannot any more (``kernel.cannot_latch``).
#: "first-stop": the A.2.5 rule that made the thesis numbers: the first v = 0 ends the run,
#: not latched (or t = T + 1/f_n). Right only when the drive cannot push the mass on after it.
CRITERIA = {"full": F.CRITERION_FULL, "first-stop": F.CRITERION_FIRST_STOP}
DEFAULT_CRITERION = "full"

_OUTCOMES = {K.OUT_LATCHED: "latched", K.OUT_STOPPED: "stopped", K.OUT_TIMEOUT: "timed out", K.OUT_FAILED: "failed",
             K.OUT_NOT_LATCHED: "not latched"}

#: why a run ended without latching
_REASONS = {
    K.SETTLED_NO_CONTACT: "after the pulse the free mass cannot reach the latch again",
    K.SETTLED_ENERGY: "after the pulse the energy is below the spring energy at ybar",
    K.SETTLED_JAMMED: "after the pulse mass and latch are stuck in contact",
}


#: the models with a "full" event: the 2DOF kernel, and the single-factor 1DOF model with its
#: slaved latch (:mod:`.one_dof_full`, a cheap fidelity of the 2DOF one)
FULL_MODELS = ("2dof", "1dof-single")


def resolve_criterion(criterion: str | None, model: str = "2dof") -> str:
    """The latch criterion to use: ``None`` means "full" for the 2DOF model.

    The 1DOF models (A.2.2) default to the first-stop rule, which their thesis numbers use:
    ``None`` means "first-stop" there. "1dof-single" also has a "full" event
    (:mod:`.one_dof_full`: reversal, stick and release of the mass on the slaved latches), a
    cheap fidelity of the 2DOF one; the printed "1dof" (factor 2) refuses it.
    """
    if criterion is None:
        return DEFAULT_CRITERION if model == "2dof" else "first-stop"
    if criterion not in CRITERIA:
        raise ValueError(f"unknown criterion {criterion!r}; choose one of {', '.join(CRITERIA)}")
    if criterion == "full" and model not in FULL_MODELS:
        raise ValueError(f"criterion 'full' needs the 2dof or the 1dof-single model (got model {model!r}); "
                         "the printed 1DOF model only has criterion 'first-stop'")
    return criterion

_PHASES = {F.PHASE_PRE_CONTACT: "pre-contact", F.PHASE_CONTACT: "contact", F.PHASE_POST_LATCH: "post-latch"}


def _failure(res: np.ndarray) -> str:
    """Why the kernel gave up ("" unless the outcome is "failed")."""
    if int(res[K.R_OUTCOME]) != K.OUT_FAILED:
        return ""
    reason, t = int(res[K.R_FAILURE]), res[K.R_T_END]
    steps = int(res[K.R_STEPS]) + int(res[K.R_REJECTED])
    if reason == K.FAIL_STEP_BUDGET:
        return f"step budget exhausted after {steps} steps at t = {t:.9g} s"
    if reason == K.FAIL_STEP_UNDERFLOW:
        return f"step size underflow at t = {t:.9g} s (the step was rejected until t + h == t)"
    return f"integration failed at t = {t:.9g} s"

def _reason(res: np.ndarray) -> str:
    """Why the run ended without latching ("" when it latched or failed)."""
    outcome = int(res[K.R_OUTCOME])
    if outcome == K.OUT_NOT_LATCHED:
        return _REASONS.get(int(res[K.R_REASON]), "not latched")
    if outcome == K.OUT_STOPPED:
        return "the mass stopped (first-stop rule, A.2.5)"
    if outcome == K.OUT_TIMEOUT:
        return "t reached T + 1/f_n (first-stop rule, A.2.5)"
    return ""


#: A.2.5 ``shock_final``: zm = 3e-7 -> cm = 2 zm sqrt(k/M) (N s/m as printed), latch zeta = 0.1.
POST_LATCH_ZM = 3e-7
POST_LATCH_ZETA = 0.1
FRAME_STOP = 170e-6

#: Largest friction coefficient accepted anywhere (API, specs, CLI). Measured silicon values
#: are 0.1-1 (the thesis fits 0.55-0.77 in Section 5.1); the bound only catches typos.
MAX_FRICTION = 5.0


@dataclass(frozen=True)
class Tolerances:
    """Integrator accuracy. Local error per step <= atol + rtol |s| per component.

    Positions are controlled on the scale of the contact penetration, not of the travel:
    the contact force is kc x penetration, and a latch pressed by its own spring sits at
    a penetration of about delta_ref = kl (r - di) / kc (0.2 nm for Design 2, 4 pm for the
    0.1 N/m latch of Table 4.4). Unless given explicitly, atol_position is
    ``penetration_fraction`` x delta_ref and atol_velocity is atol_position x 1e5 /s.
    """

    # Defaults from the convergence ladders in docs/fidelity.md: ten times tighter moves
    # the Design 2 and Table 4.4 thresholds by < 1e-3 g, far inside the 0.01 g precision.
    rtol: float = 1e-4
    penetration_fraction: float = 0.5
    atol_position: float | None = None  # m
    atol_velocity: float | None = None  # m/s
    max_step: float = 2e-5  # s
    max_steps: int = 2_000_000

    def __post_init__(self) -> None:
        for name in ("rtol", "penetration_fraction", "atol_position", "atol_velocity", "max_step"):
            v = getattr(self, name)
            if v is None and name.startswith("atol"):
                continue
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"tolerance {name} must be a positive number (got {v!r})")

    def scaled(self, factor: float) -> "Tolerances":
        """All tolerances multiplied by ``factor`` (0.1 = ten times tighter)."""
        return Tolerances(
            self.rtol * factor,
            self.penetration_fraction * factor,
            None if self.atol_position is None else self.atol_position * factor,
            None if self.atol_velocity is None else self.atol_velocity * factor,
            self.max_step,
            self.max_steps,
        )

    def absolute(self, lp: LumpedParameters) -> tuple[float, float]:
        """(atol_position m, atol_velocity m/s) for a design."""
        pos = self.atol_position
        if pos is None:
            pos = self.penetration_fraction * lp.kl * (lp.r - lp.di) / lp.kc
        vel = self.atol_velocity if self.atol_velocity is not None else pos * 1e5
        return pos, vel


DEFAULT_TOLERANCES = Tolerances()


@dataclass(frozen=True)
class SimulationResult:
    """Outcome of one shock event (SI units; amplitude also in g)."""

    outcome: str  # "latched", "stopped", "timed out" or "failed"
    accel_g: float
    mu: float
    model: str
    contact_time: float  # s, first mass-latch contact (nan if never)
    end_time: float  # s, latch / stop / timeout time
    end_travel: float  # m, y at the deciding event
    end_velocity: float  # m/s, v at the deciding event (speed through ybar when latched)
    min_contact_velocity: float  # m/s, slowest mass speed during the contact phase
    max_bounce: float  # m, largest loss-of-contact gap
    peak_contact_force: float  # N
    contact_losses: int
    sticks: int
    steps: int
    rejected_steps: int
    events: int
    ybar: float
    failure: str = ""  # why the integration failed; "" unless outcome is "failed"
    criterion: str = DEFAULT_CRITERION  # latch criterion the run was decided under ("full" or "first-stop")
    reason: str = ""  # why the run could end not latched ("stopped": the first-stop rule)
    max_travel: float = math.nan  # m, largest travel y before latching (at a step end)
    mass_sticks: int = 0  # "full": times the mass stuck against the latch
    mass_reversals: int = 0  # "full": mass velocity reversals in contact
    trajectory: pd.DataFrame | None = field(default=None, repr=False)

    @property
    def latched(self) -> bool:
        return self.outcome == "latched"

    @property
    def latch_time(self) -> float:
        """Time the mass passes ybar (s), nan when it does not latch."""
        return self.end_time if self.latched else math.nan

    @property
    def latch_margin(self) -> float:
        """Continuous latch margin (m), > 0 iff latched.

        Latched: v_min^2 / (2 g), v_min the slowest speed on the way through the latch
        (the speed to spare); not latched: -(ybar - y) where the mass stops (remaining
        travel). The first vanishes at the threshold; the second does when the mass's
        slowest point is at ybar, and jumps otherwise, so the search must not rely on it alone.
        """
        if self.criterion == "full":
            # the whole event: the speed through ybar, or the travel short of it at the
            # farthest point reached; both vanish as the path touches ybar at the threshold
            if self.latched:
                return max(self.end_velocity, 0.0) ** 2 / (2 * G) + 1e-15
            return -(self.ybar - self.max_travel)
        if self.latched:
            v = min(self.end_velocity, self.min_contact_velocity)
            return max(v, 0.0) ** 2 / (2 * G) + 1e-15
        return -(self.ybar - self.end_travel)


def parameter_vector(lp: LumpedParameters, accel: float, mu: float, pulse: Pulse, model: str,
                     tol: Tolerances, damping: float, post_latch_until: float | None,
                     criterion: str | None) -> np.ndarray:
    """The kernel's parameter vector (``field.P_*``) of one shock event, SI units.

    ``criterion`` has no default, so no caller can fall back on a rule it did not ask for:
    None is the public default (``resolve_criterion``: "full" for 2dof, "first-stop" for 1DOF).
    """
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; choose one of {', '.join(MODELS)}")
    criterion = resolve_criterion(criterion, model)
    p = np.zeros(F.N_PARAMS)
    p[F.P_M] = lp.M
    p[F.P_K] = lp.k
    p[F.P_ML] = lp.m
    p[F.P_KL] = lp.kl
    p[F.P_KAX] = lp.kaxial
    p[F.P_KC] = lp.kc
    p[F.P_R] = lp.r
    p[F.P_DI] = lp.di
    p[F.P_YBAR] = lp.ybar
    p[F.P_YC] = lp.yc
    p[F.P_MU] = mu
    p[F.P_CMASS] = damping
    p[F.P_AMP] = accel
    # A.2.5: both ode45 calls integrate up to duration + period, period = 1/f_n. "full" has
    # no end time: it ends latched, proven not latched, or failed (step budget).
    p[F.P_TEND] = pulse.duration + 1.0 / lp.natural_frequency if criterion == "first-stop" else math.inf
    p[F.P_RTOL] = tol.rtol
    p[F.P_ATOL_POS], p[F.P_ATOL_VEL] = tol.absolute(lp)
    p[F.P_HMAX] = tol.max_step
    p[F.P_MODEL] = MODELS[model]
    p[F.P_POST] = 0.0 if post_latch_until is None else 1.0
    p[F.P_TPOST] = 0.0 if post_latch_until is None else post_latch_until
    p[F.P_POST_CMASS] = 2 * POST_LATCH_ZM * math.sqrt(lp.k / lp.M)
    p[F.P_POST_ZETA] = POST_LATCH_ZETA
    p[F.P_YFRAME] = FRAME_STOP
    p[F.P_MAXSTEPS] = tol.max_steps
    p[F.P_INV_M] = 1.0 / lp.M
    p[F.P_INV_ML] = 1.0 / lp.m
    p[F.P_KLKAX] = lp.kl * lp.kaxial
    p[F.P_CRITERION] = CRITERIA[criterion]
    p[F.P_TPULSE] = pulse.duration
    return p


def _check_number(name: str, value, lo: float, hi: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name} must be a number (got {value!r})")
    value = float(value)
    if not math.isfinite(value) or value < lo or (hi is not None and value > hi):
        rng = f">= {lo:g}" + (f" and <= {hi:g}" if hi is not None else "")
        raise ValueError(f"{name} = {value!r} must be finite and {rng}")
    return value


def simulate(design: SensorDesign | LumpedParameters, accel_g: float, mu: float = 0.3, *, pulse: Pulse | None = None,
             model: str = "2dof", damping: float = 0.0, tolerances: Tolerances = DEFAULT_TOLERANCES,
             trajectory: bool = False, post_latch_time: float | None = None,
             criterion: str | None = None, angle: float = 0.0) -> SimulationResult:
    """Simulate one shock event.

    Parameters
    ----------
    design : the sensor, or its lumped parameters directly (e.g. the A.2.3 case of Fig 4.6).
    accel_g : pulse amplitude in g (9.81 m/s^2, as in A.2.5).
    mu : mass-latch friction coefficient.
    pulse : pulse shape (default: 5.9 ms half-sine).
    model : "2dof" (default), "1dof" (A.2.2 as printed) or "1dof-single".
    damping : viscous damping coefficient on the mass, N s/m (Eq 4.32); 0 in the thesis runs.
    trajectory : also return the whole trajectory (t, y, v, x, u, F_N, phase) as a DataFrame,
        continued through the post-latch phase (A.2.5 ``shock_final``).
    post_latch_time : end of the recorded post-latch phase (s); default pulse end + 1/f_n.
    criterion : "full" (default for 2dof) or "first-stop" (A.2.5; the default of the 1DOF
        models; "1dof-single" also has "full", :mod:`.one_dof_full`); see ``CRITERIA``.
    angle : the shock's angle to the sensor's axis in the plane (rad, |angle| < pi/2); then
        ``accel_g`` is its magnitude, the axial part accel_g cos(angle) drives the mass and the
        transverse part moves it across (:mod:`.one_dof_full`; model "1dof-single" under
        "full" only, and a SensorDesign, whose suspension gives k_across).
    """
    criterion = resolve_criterion(criterion, model)
    angle = _check_number("angle", angle, -MAX_ANGLE, MAX_ANGLE)
    accel_g = _check_number("accel_g", accel_g, 0.0)
    mu = _check_number("mu", mu, 0.0, MAX_FRICTION)
    damping = _check_number("damping", damping, 0.0)
    pulse = pulse if pulse is not None else half_sine()
    if not isinstance(pulse, Pulse):
        raise ValueError(f"pulse must be a Pulse (latchopt.half_sine(5.9e-3), step(...), ...), got {pulse!r}")
    lp = design if isinstance(design, LumpedParameters) else design.lumped()
    post = None
    if trajectory:
        post = post_latch_time if post_latch_time is not None else pulse.duration + 1.0 / lp.natural_frequency
    if angle == 0.0:
        p = parameter_vector(lp, accel_g * G, mu, pulse, model, tolerances, damping, post, criterion)
    else:
        p = _off_axis_parameters(design, lp, accel_g, angle, mu, pulse, model, tolerances, damping, post, criterion)
    if model != "2dof" and criterion == "full":
        if trajectory:
            raise ValueError("trajectory = True: the 1dof-single 'full' event records no trajectory (a trajectory, "
                             "CSV or plot needs the 2dof model)")
        return _one_dof_full(lp, p, accel_g, mu, pulse, tolerances)
    # (Pulse keeps times/shape C-contiguous: the kernel views its arrays by raw pointer)
    res, rows = K.simulate_event(p, (pulse.code, pulse.duration, pulse.times, pulse.shape), pulse.breakpoints(),
                                 bool(trajectory))
    traj = None
    if trajectory:
        import pandas as pd

        traj = pd.DataFrame(rows, columns=["t", "y", "v", "x", "u", "F_N", "phase"])
        traj["phase"] = traj["phase"].astype(int).map(_PHASES)
    return SimulationResult(
        outcome=_OUTCOMES.get(int(res[K.R_OUTCOME]), "failed"),
        accel_g=accel_g,
        mu=mu,
        model=model,
        contact_time=float(res[K.R_T_CONTACT]),
        end_time=float(res[K.R_T_END]),
        end_travel=float(res[K.R_Y_END]),
        end_velocity=float(res[K.R_V_END]),
        min_contact_velocity=float(res[K.R_V_MIN]),
        max_bounce=float(res[K.R_MAX_BOUNCE]),
        peak_contact_force=float(res[K.R_PEAK_FORCE]),
        contact_losses=int(res[K.R_CONTACT_LOSSES]),
        sticks=int(res[K.R_STICKS]),
        steps=int(res[K.R_STEPS]),
        rejected_steps=int(res[K.R_REJECTED]),
        events=int(res[K.R_EVENTS]),
        ybar=lp.ybar,
        failure=_failure(res),
        criterion=criterion,
        reason=_reason(res),
        max_travel=float(res[K.R_Y_MAX]),
        mass_sticks=int(res[K.R_MASS_STICKS]),
        mass_reversals=int(res[K.R_MASS_REVERSALS]),
        trajectory=traj,
    )


#: the largest angle (rad) of an off-axis shock to the sensor's axis: 89.9 degrees
MAX_ANGLE = math.radians(89.9)


def _off_axis_parameters(design, lp: LumpedParameters, accel_g: float, angle: float, mu: float, pulse: Pulse,
                         model: str, tolerances: Tolerances, damping: float, post, criterion: str) -> np.ndarray:
    """The parameter vector of a shock at ``angle`` (rad): the axial drive accel_g cos(angle) and
    the transverse travel per axial m/s^2, M tan(angle) / k_across (P_TRAVEL)."""
    from ..suspension import suspension_stiffness

    if model != "1dof-single" or criterion != "full":
        raise ValueError(f"angle = {angle!r}: an off-axis shock is modelled by model '1dof-single' under criterion "
                         f"'full' (got {model!r}, {criterion!r}); the 2dof kernel moves both latches in unison")
    if not isinstance(design, SensorDesign):
        raise ValueError("angle: an off-axis shock needs the SensorDesign (its suspension's transverse stiffness), "
                         "not lumped parameters")
    p = parameter_vector(lp, accel_g * G * math.cos(angle), mu, pulse, model, tolerances, damping, post, criterion)
    p[F.P_TRAVEL] = lp.M * math.tan(angle) / suspension_stiffness(design).transverse
    return p


def _one_dof_full(lp: LumpedParameters, p: np.ndarray, accel_g: float, mu: float, pulse: Pulse,
                  tolerances: Tolerances) -> SimulationResult:
    """The single-factor 1DOF model's "full" event (:mod:`.one_dof_full`) as a SimulationResult.

    Its own tolerances (O.RTOL, O.ATOL_*: an explicit method on a smooth field) are scaled by
    ``tolerances.rtol`` against the default's, and ``tolerances.max_steps`` bounds its steps."""
    scale = tolerances.rtol / DEFAULT_TOLERANCES.rtol
    period = 1.0 / lp.natural_frequency
    res = O.simulate_one_dof_full(p, (pulse.code, pulse.duration, pulse.times, pulse.shape), pulse.breakpoints(),
                                  O.RTOL * scale, O.ATOL_POSITION * scale, O.ATOL_VELOCITY * scale,
                                  O.MAX_STEP_FRACTION * pulse.duration, pulse.duration + O.END_PERIODS * period,
                                  tolerances.max_steps, O.MAX_STEP_PERIODS * period)
    code = int(res[O.R1_OUTCOME])
    outcome = {O.OUT1_LATCHED: "latched", O.OUT1_NOT_LATCHED: "not latched", O.OUT1_TIMED_OUT: "timed out"}.get(
        code, "failed")
    t_end = float(res[O.R1_T_END])
    failure = reason = ""
    if outcome == "failed":
        failure = O.FAILURES.get(int(res[O.R1_FAILURE]), "integration failed") + f" at t = {t_end:.9g} s"
    elif outcome == "not latched":
        reason = _REASONS[K.SETTLED_ENERGY]
    elif outcome == "timed out":
        reason = f"undecided at pulse end + {O.END_PERIODS:g} / f_n (1dof-single 'full')"
    return SimulationResult(
        outcome=outcome, accel_g=accel_g, mu=mu, model="1dof-single",
        contact_time=float(res[O.R1_T_CONTACT]), end_time=t_end, end_travel=float(res[O.R1_Y_END]),
        end_velocity=float(res[O.R1_V_END]), min_contact_velocity=float(res[O.R1_V_MIN]),
        max_bounce=0.0, peak_contact_force=float(res[O.R1_PEAK_FORCE]), contact_losses=0, sticks=int(res[O.R1_STICKS]),
        steps=int(res[O.R1_STEPS]), rejected_steps=0, events=0, ybar=lp.ybar, failure=failure, criterion="full",
        reason=reason, max_travel=float(res[O.R1_Y_MAX]), mass_sticks=int(res[O.R1_STICKS]),
        mass_reversals=int(res[O.R1_REVERSALS]))
