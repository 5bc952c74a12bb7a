"""slewcal: design, judge and fit IMU calibrations (centrifuge, rate table).

The Python layer over the slewcal Rust library; the physics, and every number, are the
library's (the same as the `slewcal` command line prints). Every call releases the GIL. The
long ones (run_study, design, montecarlo, observe, simulate, estimate, allan) take an optional
``progress(n)`` callback, told after every unit: a fix of a covariance run, a design
evaluation, a Monte Carlo run, 100 IMU samples of a simulated record (and its last ones), a
measurement update of an estimate's pass. An exception it raises, or the KeyboardInterrupt
of Ctrl-C, stops the run at its next unit and is raised.

    >>> import slewcal
    >>> s = slewcal.Scenario.default()
    >>> s["centrifuge.arm_length_m"] = 5.0
    >>> study = slewcal.run_study(s)
    >>> study.sigma("baseball_stitch").shape        # (times, states)

``sweep`` and ``montecarlo`` take any ``concurrent.futures.Executor`` (a
ProcessPoolExecutor, Dask's ``client.get_executor()``, Ray's RayExecutor); see ``_executor``.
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
    allan,
    read_imu,
    SweepResult,
    __version__,
)
from ._executor import sweep, montecarlo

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
    "allan",
    "read_imu",
    "sweep",
    "SweepResult",
    "__version__",
]
