"""jumboctl: control system and simulator for the boom of a tunnel drill jumbo.

Public API (one line each; see each subpackage's docstring for its catalogue)
-----------------------------------------------------------------------------
fuzzy        MATLAB-exact fuzzy inference: membership functions, FIS, .fis files, lookup tables.
hydraulics   amplifier, proportional valve, cylinder, motor, pump station, oil temperature.
sensors      draw-wire, encoder, pressure and temperature sensors with faults.
control      discrete PID and the paper's fuzzy PID; motion profiles.
sim          closed-loop simulation engine, scenarios, batch runs.
metrics      stepinfo (MATLAB definitions), error integrals, disturbance metrics.
boom         boom model, kinematics, inverse kinematics, cylinder geometry, loads, coverage.
"""

from jumboctl import _cachedir

__version__ = "0.1.0"

_cachedir.configure()  # before any compiled function: numba's cache keyed by the source
