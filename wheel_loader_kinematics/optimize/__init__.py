"""
Hinge-point design optimisation: a SPEC of targets in, a loader description out.

``spec`` reads and checks the SPEC, ``design`` turns a design vector into a
hinge-point description, ``checks`` holds the constraints a designer checks
by hand (interference, reach, dead points, cylinder lengths, limit stops),
``evaluate`` evaluates a population of designs as one batch, ``search``
runs NSGA-II over it (locally, on local processes or on a Dask cluster) and
``command`` is the ``wheel-loader-kinematics optimize`` subcommand.
"""
