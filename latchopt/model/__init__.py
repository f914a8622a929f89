"""The sensor model: geometry and lumped parameters, pulses, one shock event, the threshold.

``design`` (Chapter 4, A.2.5 lumped parameters) -> ``pulses`` (chip acceleration) ->
``dynamics`` (the compiled 2DOF/1DOF event integrator and its scipy references) ->
``threshold`` (the smallest latching amplitude). Nothing here knows about optimisation,
files or the command line.
"""
