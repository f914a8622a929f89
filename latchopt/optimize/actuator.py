"""Optimising the rotational reset actuator (issue 15; thesis Section 4.8.1).

*What* is evaluated (:class:`RotationalProblem`, a pymoo Problem) is kept apart from *how* it
is searched (:func:`optimise_rotational`: pymoo's GA with a fixed seed). One design is
(L, w, r1) of the offset-beam actuator with the other fields at A.2.1's; it is driven at a
constant power (50 mW in Section 4.8.1) and scored by its free rotation per mW there, with
three failure modes of Section 4.8.1 as constraints (pymoo's g <= 0 feasible):

* peak temperature <= the plastic limit (about 550 C, Section 4.8.1: g = T / T_lim - 1);
* stress <= the 7 GPa fracture strength of silicon (Section 4.8.1, [67]): the beam's axial
  stress plus the bending stress at its ends, sigma = F_b / A + 2 E w theta / L. F_b =
  E A (delta - r1 theta) / L is the axial force the beam keeps at the free rotation theta
  (its expansion less the part the rotation relieves), and 2 E w theta / L is the outer-fibre
  stress of the end moment 4 E I theta / L, the 4I term of k_theta (Eq 4.65-4.67);
* Euler buckling "as if both beams are in line" (Section 4.8.1): F_b <= pi^2 E I / L^2 (the
  4 pi^2 E I / (2L)^2 of the 2L-long pair), g = F_b / P_E - 1. Section 4.8.1: in testing,
  free deflection "was generally limited by buckling".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymoo.core.problem import ElementwiseProblem

from ..actuators.reset import PLASTIC_LIMIT
from ..actuators.rotational import RotationalActuator, current_for_power
from ..errors import IntegrationError

__all__ = ["FRACTURE_STRESS", "ROTATIONAL_VARIABLES", "RotationalScore", "score_rotational", "RotationalProblem",
           "optimise_rotational"]

#: g of a design with no steady state at the power (thermal runaway): every constraint violated
RUNAWAY_VIOLATION = 10.0
#: Section 4.8.1: "the fracture strength of silicon is taken to be 7 GPa" (Pa)
FRACTURE_STRESS = 7e9
#: the searched fields and their bounds (m): Section 4.8.1's L range, widths from 3 um (the
#: process floor of Table 4.3's latches) to 12 um, offsets up to 10 um
ROTATIONAL_VARIABLES: dict[str, tuple[float, float]] = {
    "length": (100e-6, 800e-6), "width": (3e-6, 12e-6), "offset": (1e-6, 10e-6)}


@dataclass(frozen=True)
class RotationalScore:
    """One actuator at constant power: its rotation and the three failure margins (SI)."""

    current: float  # A
    rotation_deg: float  # free rotation
    rotation_per_mW: float  # deg / mW
    peak_temperature: float  # K
    stress: float  # Pa, axial + end bending at the free rotation
    axial_force: float  # N, one beam, compressive
    buckling_ratio: float  # axial force over the in-line Euler load

    def constraints(self, temperature_limit: float = PLASTIC_LIMIT) -> list[float]:
        """pymoo's G row: temperature, stress, buckling (each <= 0 feasible)."""
        return [self.peak_temperature / temperature_limit - 1.0, self.stress / FRACTURE_STRESS - 1.0,
                self.buckling_ratio - 1.0]


def score_rotational(actuator: RotationalActuator, power: float) -> RotationalScore:
    """The actuator at ``power`` (W): see the module docstring for each term."""
    op = current_for_power(actuator, power)
    E, A, inertia, L = actuator.youngs_modulus, actuator.area, actuator.inertia, actuator.length
    theta = op.rotation
    axial = E * A * (op.expansion - actuator.offset * theta) / L
    stress = abs(axial) / A + 2.0 * E * actuator.width * abs(theta) / L
    euler = math.pi**2 * E * inertia / L**2
    return RotationalScore(op.current, op.rotation_deg, op.rotation_deg / (power * 1e3), op.peak_temperature,
                           stress, axial, axial / euler)


class RotationalProblem(ElementwiseProblem):
    """Maximise the free rotation per mW at ``power`` (W) over (L, w, r1); three constraints."""

    def __init__(self, power: float, base: RotationalActuator | None = None,
                 temperature_limit: float = PLASTIC_LIMIT):
        self.power = power
        self.base = base or RotationalActuator()
        self.temperature_limit = temperature_limit
        lower, upper = zip(*ROTATIONAL_VARIABLES.values(), strict=True)
        super().__init__(n_var=len(ROTATIONAL_VARIABLES), n_obj=1, n_ieq_constr=3, xl=np.array(lower),
                         xu=np.array(upper))

    def actuator(self, x) -> RotationalActuator:
        return self.base.replace(**{k: float(v) for k, v in zip(ROTATIONAL_VARIABLES, x, strict=True)})

    def _evaluate(self, x, out, *args, **kwargs):
        try:
            s = score_rotational(self.actuator(x), self.power)
        except IntegrationError:  # no steady state at this power (thermal runaway): infeasible
            out["F"], out["G"] = [0.0], [RUNAWAY_VIOLATION] * 3
            return
        out["F"] = [-s.rotation_per_mW]
        out["G"] = s.constraints(self.temperature_limit)


def optimise_rotational(power: float, *, pop_size: int = 40, generations: int = 30, seed: int = 1,
                        temperature_limit: float = PLASTIC_LIMIT, progress=None):
    """pymoo GA on :class:`RotationalProblem`; returns (rows of every evaluation, best row)."""
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.core.callback import Callback
    from pymoo.optimize import minimize

    problem = RotationalProblem(power, temperature_limit=temperature_limit)
    rows: list[dict] = []

    class Record(Callback):
        def notify(self, algorithm):
            for ind in algorithm.off if algorithm.off is not None else algorithm.pop:
                rows.append(_row(problem, algorithm.n_gen, ind))
            if progress is not None:
                best = algorithm.opt[0]
                progress(f"generation {algorithm.n_gen}/{generations}: best {-best.F[0]:.5f} deg/mW, "
                         f"feasible {bool(best.CV[0] <= 0)}")

    res = minimize(problem, GA(pop_size=pop_size, eliminate_duplicates=True), ("n_gen", generations), seed=seed,
                   callback=Record(), verbose=False)
    # nothing feasible (e.g. a power no design survives): the least infeasible design
    pick = res.opt[0] if res.opt is not None and len(res.opt) else min(res.pop, key=lambda ind: ind.CV[0])
    best = _row(problem, generations, pick)
    return rows, best


def _row(problem: RotationalProblem, generation: int, ind) -> dict:
    a = problem.actuator(ind.X)
    try:
        s = score_rotational(a, problem.power)
    except IntegrationError:
        return {"generation": generation, **{f"{k}_m": getattr(a, k) for k in ROTATIONAL_VARIABLES},
                "runaway": True, "feasible": False}
    return {"generation": generation, **{f"{k}_m": getattr(a, k) for k in ROTATIONAL_VARIABLES},
            "current_A": s.current, "rotation_deg": s.rotation_deg, "rotation_per_mW": s.rotation_per_mW,
            "peak_temperature_K": s.peak_temperature, "stress_Pa": s.stress, "axial_force_N": s.axial_force,
            "buckling_ratio": s.buckling_ratio, "runaway": False, "feasible": bool(np.all(np.array(s.constraints(
                problem.temperature_limit)) <= 0))}
