"""latchopt: design latching MEMS shock sensors by simulation and multiobjective optimisation.

Model and numbers from Currano (2010), *Latching MEMS shock sensor systems*, Chapter 4 and
Appendix A.2. SI units everywhere; accelerations in g only at the API/CLI boundary.

Layers (each imports only from the ones before it): ``errors``/``units`` -> ``model`` ->
``fab`` -> ``archive`` -> ``optimize`` -> ``report`` -> ``cli``. The one exception is lazy:
``latchopt.problem`` (the pymoo Problem of a problem spec, :mod:`latchopt.optimize.factory`)
imports ``latchopt.optimize`` on first use only, never when ``latchopt`` is imported.
"""

from typing import Any

from .errors import DesignError
from .model.design import LumpedParameters, SensorDesign
from .model.dynamics.simulate import SimulationResult, Tolerances, simulate
from .model.pulses import Pulse, half_sine, sampled, step, triangle
from .model.threshold import ThresholdResult, friction_sensitivity, latch_threshold

__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    if name == "problem":  # lazy: the optimize layer sits above the model's (see the docstring)
        from .optimize.factory import problem

        return problem
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "SensorDesign",
    "LumpedParameters",
    "DesignError",
    "simulate",
    "SimulationResult",
    "Tolerances",
    "latch_threshold",
    "ThresholdResult",
    "friction_sensitivity",
    "Pulse",
    "half_sine",
    "step",
    "triangle",
    "sampled",
]
