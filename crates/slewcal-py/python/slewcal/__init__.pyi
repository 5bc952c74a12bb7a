from typing import Any, Callable, Optional
import os

import numpy as np
import numpy.typing as npt

__version__: str

class Scenario:
    """A scenario: every key of `slewcal scenario`, validated."""

    @staticmethod
    def default() -> "Scenario":
        """The embedded thesis default."""
    @staticmethod
    def from_toml(text: str) -> "Scenario":
        """Parse and validate TOML; ValueError names the key, line and allowed range."""
    @staticmethod
    def from_file(path: "str | os.PathLike[str]") -> "Scenario":
        """Read a scenario file (files it names relative to it)."""
    def to_toml(self) -> str:
        """The scenario as TOML (every key)."""
    def __getitem__(self, key: str) -> Any:
        """`s["centrifuge.arm_length_m"]`; KeyError for an unknown key."""
    def __setitem__(self, key: str, value: Any) -> None:
        """Set and validate a key; ValueError names the key and the allowed range."""

class Study:
    """What `run_study` returns."""

    @property
    def summary(self) -> dict[str, Any]:
        """summary.json's content."""
    @property
    def states(self) -> list[str]:
        """State names: the columns of `sigma`."""
    @property
    def units(self) -> list[str]:
        """The unit of every state."""
    def time_s(self, calibration: str, mission: Optional[str] = None) -> npt.NDArray[np.float64]:
        """Times (s) of a run's rows: t = 0 and every fix."""
    def sigma(self, calibration: str, mission: Optional[str] = None) -> npt.NDArray[np.float64]:
        """1σ of every state (time × state); `mission` picks a designed slew's run."""
    def index(self, mission: str, form: Optional[str] = None) -> npt.NDArray[np.float64]:
        """Mission index (m²), time × run (the runs of `index_columns(mission)`)."""
    def index_columns(self, mission: str) -> list[str]:
        """The calibration of every column of `index(mission)`."""

def run_study(scenario: Scenario, progress: Optional[Callable[[int], Any]] = None) -> Study:
    """Run every calibration the scenario lists and judge them by its missions."""

def mission(scenario: Scenario) -> list[dict[str, Any]]:
    """Solve and fly the scenario's missions (`slewcal mission --json`)."""

def design(
    scenario: Scenario,
    mission: Optional[str] = None,
    joint: bool = False,
    reorientations: int = 0,
    seed: Optional[int] = None,
    starts: Optional[int] = None,
    progress: Optional[Callable[[int], Any]] = None,
) -> dict[str, Any]:
    """Design one optimized slew (`slewcal design`): index_m2, design, slew, reorientations."""
