"""slewcal: design, judge and fit IMU calibrations (centrifuge, rate table).

The Python layer over the slewcal Rust library; the physics, and every number, are the
library's (the same as the `slewcal` command line prints). Long runs release the GIL, take an
optional ``progress(n)`` callback, and stop with KeyboardInterrupt on Ctrl-C.

    >>> import slewcal
    >>> s = slewcal.Scenario.default()
    >>> s["centrifuge.arm_length_m"] = 5.0
    >>> study = slewcal.run_study(s)
    >>> study.sigma("baseball_stitch").shape        # (times, states)
"""

from ._slewcal import Scenario, Study, run_study, mission, design, __version__

__all__ = ["Scenario", "Study", "run_study", "mission", "design", "__version__"]
