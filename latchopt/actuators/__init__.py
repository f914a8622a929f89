"""Reset actuators (thesis Sections 2.2, 3.2, 4.7, 4.8, A.2.1).

* :mod:`.vbeam`: the V-beam electro-thermal actuator (Section 4.7, Eq 4.35-4.54).
* :mod:`.rotational`: the offset-beam rotational thermal actuator (Section 4.8,
  Eq 4.55-4.73, Appendix A.2.1).

SI units inside (m, A, V, W, K, N, N m, rad), as in :mod:`latchopt.model`.
"""
