"""Type stubs of the native module (Rust, PyO3). Use the wrappers in ``granflow`` instead."""

from typing import Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

STATE_ARRAYS: List[str]

class Model:
    """A constitutive model (see ``granflow.Model``)."""

    def __init__(self, kind: str, preset: str, params_json: str, density: float, diameter: float) -> None: ...
    @property
    def kind(self) -> str: ...
    @property
    def preset(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def density(self) -> float: ...
    @property
    def diameter(self) -> float: ...
    @property
    def min_void_ratio(self) -> float: ...
    def state_json(self, void_ratio: float, shear_velocity: float) -> str:
        """One state as the JSON of ``granflow state --json``; ValueError if invalid."""
    def states(
        self, void_ratio: npt.NDArray[np.float64], shear_velocity: npt.NDArray[np.float64]
    ) -> Dict[str, object]:
        """States at pairs of two 1-D float64 arrays of one length (GIL released)."""
    def void_ratio_at_stress(self, sigma_z: float, shear_velocity: float) -> str: ...
    def shear_velocity_at_stress(self, void_ratio: float, sigma_z: float) -> str: ...
    def avalanche(self, void_ratio: float, mean_velocity: float, gravity: float) -> str: ...

class PlaneShear:
    """The plane-shear cell (see ``granflow.PlaneShearCell``)."""

    def __init__(self, text: str, format: str, source: str, sets: List[str], threads: int) -> None: ...
    @staticmethod
    def from_checkpoint(path: str, threads: int) -> "PlaneShear": ...
    def save_checkpoint(self, path: str) -> None: ...
    def advance(self, max_steps: int) -> None: ...
    @property
    def finished(self) -> bool: ...
    def progress(self) -> Tuple[str, int, int, float]:
        """(phase, step, estimated total steps, shear time in s or −1 before shearing)."""
    def summary_json(self) -> str: ...
    def timeseries(self) -> Dict[str, object]: ...
    def profiles(self) -> Dict[str, object]: ...

def incline(
    text: str, format: str, source: str, sets: List[str], guess: Optional[Dict[str, List[float]]] = None
) -> Tuple[str, Optional[Dict[str, object]]]:
    """(summary JSON, profile columns or None when unconverged)."""

def presets() -> List[str]:
    """The names of the parameter presets."""

def version() -> str:
    """The version shared by the crates, the CLI and this package."""
