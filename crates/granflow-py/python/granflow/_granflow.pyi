"""Type stubs of the native module (Rust, PyO3). Use the wrappers in ``granflow`` instead."""

from typing import Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

STATE_ARRAYS: List[str]
#: Defaults of ``fit_framework``'s options (those of ``granflow fit framework``).
FRAMEWORK_DEFAULTS: Dict[str, float]
#: Defaults of ``fit_model``'s ``random_starts``, ``seed`` and ``error_floor``.
FIT_MODEL_DEFAULTS: Dict[str, float]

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

class Chute:
    """The inclined chute (see ``granflow.ChuteCell``)."""

    def __init__(self, text: str, format: str, source: str, sets: List[str], threads: int) -> None: ...
    @staticmethod
    def from_checkpoint(path: str, threads: int) -> "Chute": ...
    def save_checkpoint(self, path: str) -> None: ...
    def advance(self, max_steps: int) -> None: ...
    @property
    def finished(self) -> bool: ...
    def progress(self) -> Tuple[str, int, int, float]:
        """(phase, step, estimated total steps, flow time in s or −1 before the flow)."""
    def summary_json(self) -> str: ...
    def flat_summary_json(self) -> str:
        """The flat JSON of summary.json (``x`` and ``x_err``, no layers)."""
    def profile(self) -> Dict[str, object]:
        """Arrays named as profile.csv's columns."""
    def timeseries(self) -> Dict[str, object]: ...

class RingShear:
    """The ring shear cell (see ``granflow.RingShearCell``)."""

    def __init__(self, text: str, format: str, source: str, sets: List[str], threads: int) -> None: ...
    @staticmethod
    def from_checkpoint(path: str, threads: int) -> "RingShear": ...
    def save_checkpoint(self, path: str) -> None: ...
    def advance(self, max_steps: int) -> None: ...
    @property
    def finished(self) -> bool: ...
    def progress(self) -> Tuple[str, int, int, float]:
        """(phase, step, estimated total steps, shear time in s or −1 before shearing)."""
    def summary_json(self) -> str: ...
    def timeseries(self) -> Dict[str, object]: ...
    def vertical_profile(self) -> Dict[str, object]: ...
    def radial_profile(self) -> Dict[str, object]: ...

def incline(
    text: str, format: str, source: str, sets: List[str], guess: Optional[Dict[str, List[float]]] = None
) -> Tuple[str, Optional[Dict[str, object]]]:
    """(summary JSON, profile columns or None when unconverged)."""

def presets() -> List[str]:
    """The names of the parameter presets."""

def version() -> str:
    """The version shared by the crates, the CLI and this package."""

def fit_framework(
    text: str,
    source: Optional[str],
    quasi_static_inertial_number: float,
    kinetic_tolerance: float,
    group_tolerance: float,
    max_solid_fraction: float,
    restitution: float,
    strict: bool,
) -> str:
    """The framework fitted to the points table ``text`` (``source``: its path or None), GIL
    released: the JSON of ``framework.json`` plus ``points`` (see ``granflow.fit_framework``);
    ValueError for a bad table or option, or with ``strict`` a part not fitted."""

def fit_model(
    text: str,
    source: Optional[str],
    model: str,
    preset: Optional[str],
    params_json: Optional[str],
    params_source: Optional[str],
    fixed: List[Tuple[str, Optional[float]]],
    freed: List[str],
    bounds: List[Tuple[str, float, float]],
    reference: Optional[str],
    random_starts: int,
    seed: int,
    error_floor: float,
    include_unsteady: bool,
    formulation: str = "stresses",
) -> str:
    """A model's parameters fitted to the points table ``text``, GIL released: the JSON of
    ``fit.json`` plus ``params_toml`` (see ``granflow.fit_model``); ValueError for bad input,
    RuntimeError when no fit was found."""

def toml_to_json(text: str, source: str) -> str:
    """A TOML text's table as JSON; ValueError naming ``source`` and the line."""

def campaign_points(text: str, format: str, source: str, base_dir: str) -> str:
    """A campaign (``format`` ``"toml"`` or ``"json"``) expanded to its points, ``base_config``
    read relative to ``base_dir``: a JSON list of ``name``, ``index``, ``series``, ``chain``,
    ``starts_from``, ``settings`` ([key, value] pairs), ``cell``, ``config`` (see
    ``granflow.campaign_points``)."""
