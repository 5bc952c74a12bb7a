"""slewcal: design, judge and fit IMU calibrations (centrifuge, rate table).

The Python layer over the slewcal Rust library; the physics, and every number, are the
library's (the same as the `slewcal` command line prints). Every call releases the GIL. The
long ones (run_study, design, montecarlo) take an optional ``progress(n)`` callback, told
after every fix, design evaluation or Monte Carlo run: an exception it raises, or the
KeyboardInterrupt of Ctrl-C, stops the run at its next unit and is raised. observe, simulate
and estimate take no callback and run to their end.

    >>> import slewcal
    >>> s = slewcal.Scenario.default()
    >>> s["centrifuge.arm_length_m"] = 5.0
    >>> study = slewcal.run_study(s)
    >>> study.sigma("baseball_stitch").shape        # (times, states)
"""

from ._slewcal import (
    Scenario,
    Study,
    run_study,
    mission,
    design,
    observe,
    simulate,
    estimate,
    montecarlo,
    __version__,
)

__all__ = [
    "Scenario",
    "Study",
    "run_study",
    "mission",
    "design",
    "observe",
    "simulate",
    "estimate",
    "montecarlo",
    "__version__",
]
