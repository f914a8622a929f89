"""Fabricated sensors: effective (as-built) widths identified from harmonic measurements.

A :class:`~latchopt.model.design.SensorDesign` is what is drawn; its ``etch_bias`` and
``fabricated()`` say what the process makes of it. ``identify`` goes the other way, as
Section 3.1.5 of the thesis does: from a measured sensor resonance (Table 3.2) or latch
resonance (Table 3.3) to the spring or latch width, stiffness, damping ratio (Eq 3.2) and the
etch bias implied.
"""

from .identify import (
    Identification,
    LatchIdentification,
    SensorIdentification,
    identify,
    identify_latch,
    identify_sensor,
)

__all__ = [
    "identify",
    "identify_sensor",
    "identify_latch",
    "Identification",
    "SensorIdentification",
    "LatchIdentification",
]
