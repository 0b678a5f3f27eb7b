"""auvnav: sonar-based AUV navigation with a potential-function map and an LMS estimator.

The modules of this package are the thesis's algorithms as plain Python (no FMI):
vehicle (Eq. 2.1-2.3), environment and potential (Eq. 2.4-2.6, 4.2-4.4), sonar
(Appendix B), navigator (Eq. 2.11-2.15) and smoother (Appendix D).  The co-simulation
tooling (SSP files, the FMU build, the master) lives in :mod:`auvnav.cosim`.
"""

__version__ = "0.1.0"
