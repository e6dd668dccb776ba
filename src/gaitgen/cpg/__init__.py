"""Central pattern generators: oscillator models that integrate a whole population at once.

All models share `Oscillator` (reset, step, targets, set_params) and the phase convention
target = offset + amplitude * sin(phase), phase advancing at 1 / tau rad/s; `trajectory`
precomputes an open-loop episode. Networks (joints, connections, mirror symmetry) are in
`gaitgen.cpg.network`, signal measurements in `gaitgen.cpg.analysis`.
"""

from gaitgen.cpg.analysis import amplitude, mean_period, phase_difference, phase_differences, upward_crossings, wrap
from gaitgen.cpg.base import PARAM_RATE, Oscillator, trajectory
from gaitgen.cpg.fourier import Fourier, Sine
from gaitgen.cpg.limit_cycle import LimitCycle
from gaitgen.cpg.network import Connection, JointParams, NetworkSpec, mirror, mirror_names

__all__ = [
    "PARAM_RATE",
    "Connection",
    "Fourier",
    "JointParams",
    "LimitCycle",
    "NetworkSpec",
    "Oscillator",
    "Sine",
    "amplitude",
    "mean_period",
    "mirror",
    "mirror_names",
    "phase_difference",
    "phase_differences",
    "trajectory",
    "upward_crossings",
    "wrap",
]
