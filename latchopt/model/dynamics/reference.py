"""Plain scipy ``solve_ivp`` implementations of the printed A.2.5 equations (reference only).

``friction="sign"`` is the MATLAB structure translated directly: one right-hand side per
phase with sign() and max(delta, 0) inside, ode45-style terminal events (y = yc / y = ybar
rising, v = 0 falling) and the same end time. It is slow: the contact mode is 12-16 MHz
and the switches are stepped across, so an explicit method must take nanosecond steps,
and the latch's stick phases become sign(u) chatter. On stiffer latches (kl ~ 5 N/m and
up) DOP853 at rtol 1e-8 takes half an hour to over an hour per run and can latch below the
Coulomb limit (see tests/test_reference.py). On the kl = 25 N/m design of docs/criterion.md
("The stiff-latch disagreement") the cause is the mass' printed sign(v) at the terminal stop,
not sign(u): the mass stops inside static friction, so an explicit stepper hovers at
v ~ 1e-14 m/s instead of crossing zero, the stop event never fires, and the rising pulse
pushes it on to latch.

``friction="coulomb"`` integrates the same equations piecewise, each switch a terminal
event located by scipy: contact lost/regained (delta = 0), latch velocity reversal (u = 0)
followed by the Coulomb decision (slide either way, or stick while |N| <= mu F sin), and
stick release. That is the limit of the chatter and the model the compiled kernel
integrates, written independently (scipy DOP853 and its root finder, plain Python mode
logic); 10-30 s per run at rtol 1e-8 on any Table 4.3 design.

``criterion="full"`` (with ``friction="coulomb"``) follows the whole shock event instead of
ending at the first v = 0: the mass friction sign becomes a mode like the latch's (sliding
forward, sliding back, or stuck against the latch with v held at 0), its reversal v = 0
and its stick release (which depends on t through a(t)) are located events too, contact
may be lost and regained any number of times, and after the pulse the run ends not
latched only on a proof: no further contact, energy below k ybar^2/2, or mass and latch
both stuck. Off contact after the pulse mass and latch are undamped free oscillators, so
the quantities the first two proofs use are invariant there, and checking them where an
off-contact segment starts is checking them all along it. A run that reaches a generous
time limit raises instead of returning an outcome. 5-60 s per run at rtol 1e-8 on Design 2
(5.9 and 20 ms) and the random designs of tests/test_reference.py.

:func:`reference_one_dof_full` is the single-factor 1DOF model's "full" event
(:mod:`.one_dof_full`) written the same way: the latch slaved to the mass (Eq 4.13's
geometry), the mass sliding forward, back or stuck, each switch a located event, the
energy proof after the pulse. Under a second per run.

None shares anything with the compiled kernel but the lumped parameters, so agreement
with either is a real check. Used by the tests (marked slow where they take minutes) and benchmarks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ..design import LumpedParameters, SensorDesign
from ..pulses import G, Pulse, half_sine

__all__ = ["reference_simulate", "ReferenceResult", "reference_one_dof_full"]


@dataclass(frozen=True)
class ReferenceResult:
    outcome: str
    contact_time: float
    end_time: float
    end_travel: float
    end_velocity: float
    nfev: int
    reason: str = ""  # criterion "full": the proof that ended a run not latched
    log: tuple = field(default=(), repr=False)  # criterion "full": (t, event, contact, sx, sy, y, v, x, u) per switch

    @property
    def latched(self) -> bool:
        return self.outcome == "latched"

    def count(self, event: str) -> int:
        """How many times ``event`` (a name in ``log``, e.g. "lost", "mass stuck") occurred."""
        return sum(1 for entry in self.log if entry[1] == event)


def reference_simulate(design: SensorDesign | LumpedParameters, accel_g: float, mu: float, *,
                       pulse: Pulse | None = None, rtol: float = 1e-10, atol_position: float = 1e-14,
                       atol_velocity: float = 1e-9, method: str = "DOP853",
                       friction: str = "sign", criterion: str = "first-stop") -> ReferenceResult:
    """One shock event with scipy ``solve_ivp``.

    friction : "sign" (default) steps across the printed sign(u) and max(delta, 0), as
        ode45 did; the latch's stick phases become chatter that an explicit method resolves
        only with tiny steps (up to hours per run on stiff latches). "coulomb" integrates the
        same equations piecewise: contact loss/regain and latch velocity reversal end a
        solve_ivp segment (terminal events), a reversal is followed by the Coulomb
        decision (slide either way, or stick while |N| <= mu F sin), and a stick ends when
        the drive exceeds that bound. This is the limit the chatter converges to, and the
        model the kernel integrates; here it is written with scipy's own event location.
    criterion : "first-stop" (default): A.2.5's rule, the first v = 0 ends the run
        ("stopped"), as does t = T + 1/f_n ("timed out"). "full" (needs friction="coulomb"):
        the whole event, mass reversal and stick-slip included, until "latched" or a proof
        of "not latched" (``reason``); the switches are listed in ``log``. Raises
        RuntimeError if the run reaches T + 50/f_n undecided.
    """
    if friction not in ("sign", "coulomb"):
        raise ValueError(f"friction must be 'sign' or 'coulomb' (got {friction!r})")
    if criterion not in ("first-stop", "full"):
        raise ValueError(f"criterion must be 'first-stop' or 'full' (got {criterion!r})")
    if criterion == "full" and friction != "coulomb":
        raise ValueError("criterion 'full' needs friction='coulomb' (the mass's stick-slip is a located switch)")
    lp = design if isinstance(design, LumpedParameters) else design.lumped()
    pulse = pulse if pulse is not None else half_sine()
    amp = accel_g * G
    T = pulse.duration
    t_end = T + 1.0 / lp.natural_frequency
    M, k, m, kl, kax, kc = lp.M, lp.k, lp.m, lp.kl, lp.kaxial, lp.kc
    r, di, ybar = lp.r, lp.di, lp.ybar

    def accel(t):
        if pulse.kind != "half-sine":
            return amp * float(pulse(t))
        return amp * math.sin(math.pi * t / T) if t <= T else 0.0

    def shock_init(t, s):  # A.2.5 shock_init
        return [s[1], accel(t) - k * s[0] / M, 0.0, 0.0]

    def latchfr(t, s):  # A.2.5 latchfr
        y, v, x, u = s
        yl = ybar - y
        d = math.sqrt(yl * yl + (r + di + x) ** 2)
        int2 = 2 * r - d
        theta = math.asin(yl / (2 * r - int2))  # before clamping, as printed
        if int2 < 0:
            int2 = 0.0
        kl_eff = 1.0 / (math.cos(theta) ** 2 / kl + math.sin(theta) ** 2 / kax)
        fn = (kl_eff + kc) * int2
        ydd = (accel(t) - k * y / M - 2 * fn * yl / d / M
               - np.sign(v) * 2 * mu * fn * (r + di + x) / (2 * r - int2) / M)
        xdd = (-kl * x + kc * int2 * (r + di + x) / d - np.sign(u) * mu * fn * math.sin(theta)) / m
        return [v, ydd, u, xdd]

    def reach(level):
        def ev(t, s):
            return s[0] - level
        ev.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads event attributes
        ev.direction = 1  # type: ignore[attr-defined]
        return ev

    def stop(t, s):
        return s[1]
    stop.terminal = True  # type: ignore[attr-defined]
    stop.direction = -1  # type: ignore[attr-defined]

    atol = [atol_position, atol_velocity, atol_position, atol_velocity]
    if criterion == "full":
        breaks = sorted({float(b) for b in pulse.breakpoints()} | {T})
        return _full_event(lp, accel, mu, T, breaks, {"method": method, "rtol": rtol, "atol": atol})
    # pre-contact: the pulse end is a kink, so integrate the two pieces separately
    s0 = np.zeros(4)
    nfev = 0
    t0 = 0.0
    contact_time = math.nan
    for seg_end in (min(T, t_end), t_end):
        if seg_end <= t0:
            continue
        sol = solve_ivp(shock_init, (t0, seg_end), s0, method=method, rtol=rtol, atol=atol,
                        events=[reach(lp.yc), stop], max_step=T / 50, t_eval=[seg_end])
        nfev += sol.nfev
        if sol.status == 1:
            if len(sol.t_events[1]):
                return ReferenceResult("stopped", math.nan, sol.t_events[1][0], sol.y_events[1][0][0], 0.0, nfev)
            contact_time = sol.t_events[0][0]
            s0 = sol.y_events[0][0]
            t0 = contact_time
            break
        s0, t0 = sol.y[:, -1], seg_end
    else:
        return ReferenceResult("timed out", math.nan, t_end, s0[0], s0[1], nfev)
    if friction == "coulomb":
        return _coulomb_contact(lp, accel, mu, s0, t0, contact_time, T, t_end, nfev,
                                {"method": method, "rtol": rtol, "atol": atol})
    for seg_end in ((T, t_end) if t0 < T else (t_end,)):
        # t_eval at the end only: millions of nanosecond steps are not kept in memory
        sol = solve_ivp(latchfr, (t0, seg_end), s0, method=method, rtol=rtol, atol=atol,
                        events=[reach(ybar), stop], first_step=1e-12, max_step=1e-7, t_eval=[seg_end])
        nfev += sol.nfev
        if sol.status == 1:
            if len(sol.t_events[0]):
                return ReferenceResult("latched", contact_time, sol.t_events[0][0], ybar, sol.y_events[0][0][1], nfev)
            return ReferenceResult("stopped", contact_time, sol.t_events[1][0], sol.y_events[1][0][0], 0.0, nfev)
        s0, t0 = sol.y[:, -1], seg_end
    return ReferenceResult("timed out", contact_time, t_end, s0[0], s0[1], nfev)


def _coulomb_contact(lp: LumpedParameters, accel, mu: float, s0, t0: float, contact_time: float,
                     T: float, t_end: float, nfev: int, options: dict) -> ReferenceResult:
    """Contact phase (A.2.5 ``latchfr``) with the friction and contact switches as events.

    Mode: ``contact`` (delta > 0 side of the kink) and ``sx``, the latch friction sign
    (+1/-1 sliding, 0 stuck: x frozen, u = 0). The mass friction sign is +1: v > 0 until
    the terminal v = 0 event.
    """
    M, k, m, kl, kax, kc = lp.M, lp.k, lp.m, lp.kl, lp.kaxial, lp.kc
    r, di, ybar = lp.r, lp.di, lp.ybar

    def geometry(y, x):
        yl = ybar - y
        q = r + di + x
        d = math.hypot(yl, q)
        sn, cs = yl / d, q / d
        kl_eff = 1.0 / (cs * cs / kl + sn * sn / kax)
        return 2 * r - d, sn, cs, kl_eff

    def drive_and_bound(y, x):
        """(N, mu F sin): latch drive -kl x + kc delta cos and the friction bound (N)."""
        delta, sn, cs, kl_eff = geometry(y, x)
        delta = max(delta, 0.0)
        return -kl * x + kc * delta * cs, mu * (kl_eff + kc) * delta * sn

    def field(contact, sx):
        def f(t, s):
            y, v, x, u = s
            delta, sn, cs, kl_eff = geometry(y, x)
            delta = delta if contact and delta > 0 else 0.0  # max(int2, 0), and none once lost
            fn = (kl_eff + kc) * delta
            ydd = accel(t) - k * y / M - 2 * fn * (sn + mu * cs) / M
            if contact and sx == 0:
                return [v, ydd, 0.0, 0.0]
            xdd = (-kl * x + kc * delta * cs - sx * mu * fn * sn) / m
            return [v, ydd, u, xdd]
        return f

    seg_start = [t0]

    def event(fun, direction):
        # A switching function is zero where its segment starts (the switch just taken).
        # scipy's root finder would return that zero again, so at the segment start the
        # function reports the side it is leaving; a return to zero later is a real event.
        def ev(t, s):
            return fun(s) if t > seg_start[0] else -float(direction)
        ev.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads event attributes
        ev.direction = direction  # type: ignore[attr-defined]
        return ev

    def penetration(s):
        return geometry(s[0], s[2])[0]

    def excess_forward(s):  # > 0: the drive beats static friction outward
        n, bound = drive_and_bound(s[0], s[2])
        return n - bound

    def excess_backward(s):  # < 0: ... inward
        n, bound = drive_and_bound(s[0], s[2])
        return n + bound

    latched = event(lambda s: s[0] - ybar, 1)
    stopped = event(lambda s: s[1], -1)
    lost, regained = event(penetration, -1), event(penetration, 1)
    slip_up, slip_down = event(excess_forward, 1), event(excess_backward, -1)

    def decide(s):
        """Coulomb: slide the way the drive pushes if it beats the bound, else stick."""
        n, bound = drive_and_bound(s[0], s[2])
        return 1 if n - bound > 0 else (-1 if n + bound < 0 else 0)

    # first contact: delta = 0 and the latch at rest, so decide on the push to come,
    # N - mu F sin = delta (kc cos - mu (kl_eff + kc) sin) as delta grows from 0
    _, sn, cs, kl_eff = geometry(s0[0], s0[2])
    contact, sx = True, (1 if kc * cs - mu * (kl_eff + kc) * sn > 0 else 0)
    s, t = np.array(s0, dtype=float), t0
    short = 0
    while t < t_end:
        seg_end = T if t < T else t_end
        events = [latched, stopped]
        if contact:
            events.append(lost)
            if sx == 0:
                events += [slip_up, slip_down]
            else:
                events.append(event(lambda s, sx=sx: sx * s[3], -1))
        else:
            events.append(regained)
        seg_start[0] = t
        sol = solve_ivp(field(contact, sx), (t, seg_end), s, events=events, t_eval=[seg_end],
                        first_step=min(1e-10, seg_end - t), **options)
        nfev += sol.nfev
        if sol.status == -1:
            raise RuntimeError(f"solve_ivp failed at t = {t:.6g} s: {sol.message}")
        if sol.status == 0:
            s, t = sol.y[:, -1], seg_end
            continue
        which = min((te[0], i) for i, te in enumerate(sol.t_events) if len(te))[1]
        t_new, s = sol.t_events[which][0], np.array(sol.y_events[which][0])
        # a switch right at the start of a segment, again and again, would be a zero-step loop
        short = short + 1 if t_new - t < 1e-15 else 0
        if short > 20:
            raise RuntimeError(f"zero-length switching loop at t = {t:.9g} s (contact={contact}, "
                               f"sx={sx}, event {which}, state {s.tolist()})")
        t = t_new
        if which == 0:
            return ReferenceResult("latched", contact_time, t, ybar, s[1], nfev)
        if which == 1:
            return ReferenceResult("stopped", contact_time, t, s[0], 0.0, nfev)
        if contact and which == 2:
            contact = False
        elif not contact:
            contact, sx = True, (1 if s[3] > 0 else (-1 if s[3] < 0 else decide(s)))
        elif sx == 0:
            sx = 1 if which == 3 else -1
        else:  # reversal u = 0
            s[3] = 0.0
            sx = decide(s)
    return ReferenceResult("timed out", contact_time, t_end, s[0], s[1], nfev)


#: criterion "full": a run still undecided this many suspension periods after the pulse raises
FULL_TIME_LIMIT_PERIODS = 50.0
#: criterion "full": largest step (x pulse duration) while the mass is stuck during the pulse.
#: A release window narrower than a step can be missed: for a half-sine that is a release
#: amplitude within ~(pi/2 x 5e-4)^2/2 = 3e-7 of the amplitude (1e-4 g at 300 g).
STUCK_MASS_STEP = 5e-4


def _full_event(lp: LumpedParameters, accel, mu: float, T: float, breaks: list[float],
                options: dict) -> ReferenceResult:
    """The whole shock event (criterion "full"): every switch of mass and latch a located event.

    Phase "pre-contact" until the first y = yc, then "contact" for ever after, with the
    mode (contact, sx, sy): ``contact`` the delta > 0 side of the kink, ``sx`` / ``sy`` the
    friction signs of latch / mass (+1 or -1 sliding, 0 stuck with its position and
    velocity held). Off contact both move freely and sx, sy are unused.
    """
    M, k, m, kl, kax, kc = lp.M, lp.k, lp.m, lp.kl, lp.kaxial, lp.kc
    r, di, ybar, yc = lp.r, lp.di, lp.ybar, lp.yc
    t_limit = T + FULL_TIME_LIMIT_PERIODS / lp.natural_frequency
    breaks = [b for b in breaks if b > 0.0]

    def geometry(y, x):
        """(delta, sin, cos, kl_eff) of the cylinder contact; delta unclamped."""
        pp = ybar - y
        q = r + di + x
        d = math.hypot(pp, q)
        sn, cs = pp / d, q / d
        return 2 * r - d, sn, cs, 1.0 / (cs * cs / kl + sn * sn / kax)

    def force(y, x):
        """(delta+, sin, cos, kl_eff, F = (kl_eff + kc) delta+)."""
        delta, sn, cs, kl_eff = geometry(y, x)
        delta = max(delta, 0.0)
        return delta, sn, cs, kl_eff, (kl_eff + kc) * delta

    def latch_drive(y, x):
        """(N, bound): the latch's drive -kl x + kc delta+ cos and its friction bound mu F sin."""
        delta, sn, cs, _, f = force(y, x)
        return -kl * x + kc * delta * cs, mu * f * sn

    def mass_drive(t, y, x):
        """(N_m, B_m): the force on the mass without friction, M a - k y - 2 F sin, and 2 mu F cos."""
        _, sn, cs, _, f = force(y, x)
        return M * accel(t) - k * y - 2 * f * sn, 2 * mu * f * cs

    def coulomb(n, bound):
        return 1 if n - bound > 0 else (-1 if n + bound < 0 else 0)

    def field(pre, contact, sx, sy):
        def f(t, s):
            y, v, x, u = s
            a = accel(t)
            if pre:
                return [v, a - k * y / M, 0.0, 0.0]
            if not contact:
                return [v, a - k * y / M, u, -kl * x / m]
            delta, sn, cs, _, fn = force(y, x)
            mass = [0.0, 0.0] if sy == 0 else [v, a - k * y / M - 2 * fn * (sn + sy * mu * cs) / M]
            latch = [0.0, 0.0] if sx == 0 else [u, (-kl * x + kc * delta * cs - sx * mu * fn * sn) / m]
            return mass + latch
        return f

    seg_start = [0.0]

    def event(fun, direction):
        # As in _coulomb_contact: at its segment's start a switching function reports the
        # side it is leaving (the switch just taken sits there); a later zero is an event.
        def ev(t, s):
            return fun(t, s) if t > seg_start[0] else -float(direction)
        ev.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads event attributes
        ev.direction = direction  # type: ignore[attr-defined]
        return ev

    ev_latched = ("latched", event(lambda t, s: s[0] - ybar, 1))
    ev_arrive = ("first contact", event(lambda t, s: s[0] - yc, 1))
    ev_lost = ("lost", event(lambda t, s: geometry(s[0], s[2])[0], -1))
    ev_regained = ("regained", event(lambda t, s: geometry(s[0], s[2])[0], 1))

    def latch_excess(sign):  # sign * N - bound: > 0 once the drive beats static friction that way
        def g(t, s):
            n, bound = latch_drive(s[0], s[2])
            return sign * n - bound
        return g

    def mass_excess(sign):
        def g(t, s):
            n, bound = mass_drive(t, s[0], s[2])
            return sign * n - bound
        return g

    ev_latch_release = [("latch slips +", event(latch_excess(1), 1)), ("latch slips -", event(latch_excess(-1), 1))]
    ev_mass_release = [("mass slips +", event(mass_excess(1), 1)), ("mass slips -", event(mass_excess(-1), 1))]
    ev_latch_reversal = {sx: ("latch reversal", event(lambda t, s, sx=sx: sx * s[3], -1)) for sx in (1, -1)}
    ev_mass_reversal = {sy: ("mass reversal", event(lambda t, s, sy=sy: sy * s[1], -1)) for sy in (1, -1)}

    def passivity(t, s):
        """mu (kl_eff + kc) cos - kl_eff sin: >= 0 where the contact cannot feed the mass."""
        delta, sn, cs, kl_eff = geometry(s[0], s[2])
        return 1.0 if delta <= 0 else mu * (kl_eff + kc) * cs - kl_eff * sn
    passivity.direction = -1  # type: ignore[attr-defined]  # non-terminal

    def settled(s, pre, contact, sx, sy, passive):
        """Why the mass can never latch from s after the pulse, or "" if that is not proven."""
        if not pre and contact:
            return "jammed" if sx == 0 and sy == 0 else ""
        y, v, x, u = s
        e_mass = 0.5 * M * v * v + 0.5 * k * y * y
        amplitude = math.sqrt(x * x + m * u * u / kl)
        q_min = max(r + di - amplitude, 0.0)
        y_touch = ybar - math.sqrt(max(4 * r * r - q_min * q_min, 0.0))
        if y_touch > 0 and e_mass < 0.5 * k * y_touch * y_touch:
            return "no further contact"
        if passive and e_mass + kl * x * x + m * u * u < 0.5 * k * ybar * ybar:
            return "energy below ybar"
        return ""

    pre, contact, sx, sy = True, False, 0, 1
    passive = True  # every contact after the pulse so far satisfied passivity >= 0
    s, t = np.zeros(4), 0.0
    contact_time = math.nan
    nfev = 0
    short = 0
    log: list[tuple] = []
    while True:
        in_contact = not pre and contact
        if t >= T:
            if in_contact and passivity(t, s) < 0:
                passive = False
            reason = settled(s, pre, contact, sx, sy, passive)
            if reason:
                return ReferenceResult("not latched", contact_time, t, s[0], s[1], nfev, reason, tuple(log))
        if t >= t_limit:
            raise RuntimeError(f"criterion 'full': undecided at the time limit t = {t:.6g} s "
                               f"(T + {FULL_TIME_LIMIT_PERIODS:g}/f_n; pre={pre}, contact={contact}, "
                               f"sx={sx}, sy={sy}, state {s.tolist()}, {len(log)} switches)")
        seg_end = next((b for b in breaks if b > t), t_limit)
        if pre:
            named = [ev_arrive]
        elif not contact:
            named = [ev_latched, ev_regained]
        else:
            named = [ev_latched, ev_lost]
            named += ev_latch_release if sx == 0 else [ev_latch_reversal[sx]]
            named += ev_mass_release if sy == 0 else [ev_mass_reversal[sy]]
        events = [ev for _, ev in named]
        watch_passivity = in_contact and t >= T and passive
        if watch_passivity:
            events.append(passivity)
        seg_start[0] = t
        step = {"max_step": T / 50} if pre else {"first_step": min(1e-10, seg_end - t)}
        if in_contact and sy == 0 and t < T:
            # A stuck mass releases on a(t). With the latch stuck too the field is zero, the
            # error estimate vanishes and the steps grow without bound; scipy compares the
            # event signs only at step ends, so a release window around the pulse peak
            # (~T/80 wide 0.05 g above a release threshold) would be stepped over.
            step["max_step"] = T * STUCK_MASS_STEP
        sol = solve_ivp(field(pre, contact, sx, sy), (t, seg_end), s, events=events, t_eval=[seg_end],
                        **step, **options)
        nfev += sol.nfev
        if sol.status == -1:
            raise RuntimeError(f"solve_ivp failed at t = {t:.6g} s: {sol.message}")
        if watch_passivity and len(sol.t_events[-1]):
            passive = False
        if sol.status == 0:
            s, t = np.array(sol.y[:, -1]), seg_end
            if in_contact and sy == 0:
                # a pulse breakpoint may step the drive on a stuck mass past its friction bound
                n, bound = mass_drive(t, s[0], s[2])
                if abs(n) - bound > 0:
                    sy = 1 if n > 0 else -1
                    log.append((float(t), "mass slips +" if sy > 0 else "mass slips -", contact, sx, sy, *s.tolist()))
            continue
        which = min((te[0], i) for i, te in enumerate(sol.t_events[:len(named)]) if len(te))[1]
        t_new, s = sol.t_events[which][0], np.array(sol.y_events[which][0])
        short = short + 1 if t_new - t < 1e-15 else 0
        if short > 20:
            raise RuntimeError(f"zero-length switching loop at t = {t:.9g} s (contact={contact}, sx={sx}, "
                               f"sy={sy}, event {named[which][0]!r}, state {s.tolist()})")
        t = t_new
        name = named[which][0]
        if name == "latched":
            log.append((float(t), name, contact, sx, sy, *s.tolist()))
            return ReferenceResult("latched", contact_time, t, ybar, s[1], nfev, "", tuple(log))
        if name == "first contact":
            # the latch is at rest and delta = 0: decide its motion on the push to come,
            # N - mu F sin = delta (kc cos - mu (kl_eff + kc) sin) as delta grows from 0
            _, sn, cs, kl_eff = geometry(s[0], s[2])
            pre, contact, sy = False, True, 1
            sx = 1 if kc * cs - mu * (kl_eff + kc) * sn > 0 else 0
            contact_time = t
        elif name == "lost":
            contact = False
        elif name == "regained":
            contact = True
            sx = 1 if s[3] > 0 else (-1 if s[3] < 0 else coulomb(*latch_drive(s[0], s[2])))
            if sx == 0:
                s[3] = 0.0
            sy = 1 if s[1] > 0 else (-1 if s[1] < 0 else coulomb(*mass_drive(t, s[0], s[2])))
            if sy == 0:
                s[1] = 0.0
        elif name == "latch reversal":
            s[3] = 0.0
            sx = coulomb(*latch_drive(s[0], s[2]))
        elif name.startswith("latch slips"):
            sx = 1 if name.endswith("+") else -1
        elif name == "mass reversal":
            s[1] = 0.0
            sy = coulomb(*mass_drive(t, s[0], s[2]))
        else:  # mass slips +/-
            sy = 1 if name.endswith("+") else -1
        if name in ("latch reversal", "regained") and sx == 0:
            log.append((float(t), "latch stuck", contact, sx, sy, *s.tolist()))
        if name in ("mass reversal", "regained") and sy == 0:
            log.append((float(t), "mass stuck", contact, sx, sy, *s.tolist()))
        log.append((float(t), name, contact, sx, sy, *s.tolist()))


def reference_one_dof_full(design: SensorDesign | LumpedParameters, accel_g: float, mu: float, *,
                           pulse: Pulse | None = None, rtol: float = 1e-10) -> ReferenceResult:
    """The single-factor 1DOF "full" event (see :mod:`.one_dof_full`) with scipy DOP853.

    Modes: off contact (y < yc), sliding forward / back (friction sign s = sgn v), stuck
    (v = 0 while R_-(y) <= M a(t) - k y <= R_+(y)). R_s(y) = 2 kl x (sin + s mu cos) /
    (cos - s mu sin), x = 2r cos - r - di, sin = (ybar - y)/2r. Ends latched at y = ybar,
    not latched when after the pulse M v^2/2 + k y^2/2 + kl x^2 < k ybar^2/2 + kl (r - di)^2
    (checked at each segment end and on a time grid), "timed out" 20 periods after the pulse.
    """
    pulse = pulse if pulse is not None else half_sine()
    lp = design if isinstance(design, LumpedParameters) else design.lumped()
    M, k, kl, r, di, ybar, yc = lp.M, lp.k, lp.kl, lp.r, lp.di, lp.ybar, lp.yc
    T = pulse.duration
    amp = accel_g * G
    t_limit = T + 20.0 / lp.natural_frequency
    breaks = sorted(float(b) for b in pulse.breakpoints() if 0.0 < b < t_limit)

    def accel(t):
        if not 0.0 <= t <= T:
            return 0.0
        return amp * (math.sin(math.pi * t / T) if pulse.kind == "half-sine" else float(pulse(t)))

    def deflection(y):
        sn = min(max((ybar - y) / (2 * r), -1.0), 1.0)
        return 2 * r * math.sqrt(1 - sn * sn) - r - di, sn

    def resist(y, s_):
        x, sn = deflection(y)
        if x <= 0:
            return 0.0
        cs = math.sqrt(1 - sn * sn)
        den = cs - s_ * mu * sn
        return math.inf if den <= 0 else 2 * kl * x * (sn + s_ * mu * cs) / den

    def energy(y, v):
        x, _ = deflection(y)
        return 0.5 * M * v * v + 0.5 * k * y * y + (kl * x * x if x > 0 else 0.0)

    e_latch = 0.5 * k * ybar * ybar + kl * (r - di) ** 2
    t, y, v = 0.0, 0.0, 0.0
    mode = "free"  # "free", "forward", "back", "stuck"
    contact_time = math.nan
    nfev = 0
    while True:
        if t >= T and energy(y, v) < e_latch:
            return ReferenceResult("not latched", contact_time, t, y, v, nfev, "energy")
        if t >= t_limit:
            return ReferenceResult("timed out", contact_time, t, y, v, nfev)
        t_stop = min([b for b in breaks if b > t + 1e-15] + [t_limit])
        if mode == "stuck":  # y, v held: the release functions depend on t only (a grid, then Brent)
            releases = ((lambda tt, y=y: resist(y, 1) - (M * accel(tt) - k * y), "forward"),
                        (lambda tt, y=y: (M * accel(tt) - k * y) - resist(y, -1), "back"))
            grid = np.arange(t, t_stop, STUCK_MASS_STEP * T).tolist() + [t_stop]
            hit = None
            for a_, b_ in zip(grid[:-1], grid[1:], strict=True):
                for fn, new_mode in releases:
                    if fn(b_) < 0.0:
                        tt = brentq(fn, a_, b_, xtol=1e-15)
                        hit = (tt, new_mode) if hit is None or tt < hit[0] else hit
                if hit is not None or (b_ >= T and energy(y, 0.0) < e_latch):
                    break
            if hit is not None:
                t, mode = hit
            else:  # held to the segment's end, or to where the energy proof applies
                t = b_
            continue
        s_ = {"forward": 1.0, "back": -1.0}.get(mode, 0.0)

        def f(tt, z, s_=s_, touching=mode != "free"):
            force = M * accel(tt) - k * z[0]
            if touching:
                force -= resist(z[0], s_)
            return [z[1], force / M]

        events = []
        if mode == "free":
            def enter(tt, z):
                return yc - z[0]
            events.append(enter)
        else:
            def latch(tt, z):
                return ybar - z[0]

            def leave(tt, z):
                return z[0] - yc

            def reverse(tt, z, s_=s_):
                return s_ * z[1]
            events += [latch, leave, reverse]
        for e in events:  # each a terminal switch, found as its function falls through zero
            e.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads event attributes
            e.direction = -1  # type: ignore[attr-defined]
        t_start = t
        sol = solve_ivp(f, (t, t_stop), [y, v], method="DOP853", rtol=rtol, atol=[1e-15, 1e-10], events=events,
                        max_step=T / 200, dense_output=True)
        nfev += sol.nfev
        t, y, v = float(sol.t[-1]), float(sol.y[0, -1]), float(sol.y[1, -1])
        if mode == "forward" and y >= ybar:
            # passed ybar and came back inside one step (scipy sees a sign change only between
            # step ends): the farthest point is this segment's end, so the crossing lies before it
            dense = sol.sol
            t_latch = brentq(lambda tt, dense=dense: ybar - float(dense(tt)[0]), t_start, t, xtol=1e-15)
            return ReferenceResult("latched", contact_time, t_latch, ybar, float(dense(t_latch)[1]), nfev)
        fired = [i for i, te in enumerate(sol.t_events) if te.size]
        if not fired:
            continue
        name = events[min(fired, key=lambda i: sol.t_events[i][0])].__name__
        if name == "enter":
            mode, contact_time = "forward", (contact_time if contact_time == contact_time else t)
            y = yc
        elif name == "latch":
            return ReferenceResult("latched", contact_time, t, y, v, nfev)
        elif name == "leave":
            mode, y = "free", yc
        else:  # reverse: v = 0 in contact, Coulomb decision
            v = 0.0
            drive = M * accel(t) - k * y
            if drive > resist(y, 1):
                mode = "forward"
            elif drive < resist(y, -1):
                mode = "back"
            else:
                mode = "stuck"
