"""SI conversion constants: the only place where units are converted.

Inside activecath every quantity is SI (m, rad, N, Pa, N·m, kg). Values that arrive in
or leave through a design file, the CLI or a report carry their unit in the key
(``length_mm``) and are converted by multiplying with (or dividing by) one of these.

Examples
--------
>>> 25.0 * MM
0.025
>>> round(0.5 / DEG, 6)
28.64789
"""

from __future__ import annotations

import math

MM = 1e-3  #: millimetre in metres
DEG = math.pi / 180.0  #: degree in radians
MPA = 1e6  #: megapascal in pascal
GPA = 1e9  #: gigapascal in pascal
N = 1.0  #: newton
NMM = 1e-3  #: newton-millimetre in newton-metres
MS = 1e-3  #: millisecond in seconds
G_STANDARD = 9.80665  #: standard gravity, m/s^2

__all__ = ["DEG", "GPA", "G_STANDARD", "MM", "MPA", "MS", "N", "NMM"]
