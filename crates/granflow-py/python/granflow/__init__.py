"""granflow: dry granular flow from quasi-static to collisional, from Python.

The constitutive models of the thesis *High Stress Flow Behaviour and Constitutive Modeling of
Dry Granular Materials* (Ch. 6), the steady inclined-flow solver (Sec. 6.4) and the DEM
plane-shear cell (Sec. 3.2). Every function is a thin layer over the Rust library types that the
``granflow`` command-line tool uses, so both give the same numbers for the same inputs; configs
have the same keys as the tool's TOML files (docs/configuration.md of the repository).

Quantities are SI: void ratio ``e`` (dimensionless), shear velocity ``gd`` = γ̇d in m/s,
stresses in Pa, temperature T in m²/s², density in kg/m³, diameter in m.

Bad input raises ``ValueError`` with the library's message (naming the key and its valid range);
failures of a run that are not the input's fault (a checkpoint that cannot be read, an I/O
error) raise ``RuntimeError``.
"""

from __future__ import annotations

import dataclasses
import json
import os
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _granflow
from ._granflow import STATE_ARRAYS, presets

__all__ = [
    "Model",
    "InclineResult",
    "PlaneShearResult",
    "PlaneShearCell",
    "ChuteCell",
    "ChuteResult",
    "chute",
    "framework",
    "incline",
    "plane_shear",
    "presets",
    "MODELS",
    "STATE_ARRAYS",
    "__version__",
]

__version__: str = _granflow.version()

#: The model names, as the command-line tool spells them.
MODELS = ("savage1982", "savage1998", "louge2003", "stress-coefficient", "mu-i")

ConfigLike = Union[str, "os.PathLike[str]", Mapping[str, Any]]


def _nest(flat: Mapping[str, Any]) -> Dict[str, Any]:
    """Turns dotted keys (``{"beta1.m2": 300}``) into nested dicts, merging nested input."""
    out: Dict[str, Any] = {}
    for key, value in flat.items():
        if isinstance(value, Mapping):
            value = _nest(value)
        parts = str(key).split(".")
        node = out
        for p in parts[:-1]:
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise ValueError(f"`{key}`: `{p}` is a value, not a table")
            node = nxt
        last = parts[-1]
        if isinstance(value, dict) and isinstance(node.get(last), dict):
            node[last] = {**node[last], **value}
        else:
            node[last] = value
    return out


def _plain(value: Any) -> Any:
    """NumPy scalars and arrays to plain Python (for JSON)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _assignments(overrides: Optional[Mapping[str, Any]]) -> List[str]:
    """``{"shear.bottom_velocity": 5}`` → ``["shear.bottom_velocity=5"]`` (values as TOML)."""
    out: List[str] = []

    def walk(prefix: str, value: Any) -> None:
        if isinstance(value, Mapping):
            for k, v in value.items():
                walk(f"{prefix}.{k}" if prefix else str(k), v)
        else:
            # JSON numbers, booleans, strings and arrays are TOML values too.
            out.append(f"{prefix}={json.dumps(_plain(value))}")

    for key, value in (overrides or {}).items():
        walk(str(key), value)
    return out


def _config(config: ConfigLike) -> tuple:
    """(text, format, source) of a config given as a TOML path or a dict."""
    if isinstance(config, Mapping):
        return json.dumps(_plain(_nest(config))), "json", "config dict"
    path = os.fspath(config)
    with open(path, encoding="utf-8") as f:
        return f.read(), "toml", path


class Model:
    """A constitutive model with its parameters, for particles of one density and diameter.

    Parameters
    ----------
    kind : str
        ``"savage1982"``, ``"savage1998"``, ``"louge2003"``, ``"stress-coefficient"`` or ``"mu-i"``.
    preset : str
        A named parameter set (:func:`presets`): ``"table-6.1"`` … ``"table-6.6"``, ``"jop-2006"``.
    density : float, optional
        Particle density ρ in kg/m³ (default 1095, the thesis's beads).
    diameter : float, optional
        Particle diameter d in m (default 0.04); states depend on γ̇d only, d converts it to γ̇.
    params : dict, optional
        Parameter overrides with the keys of a ``--params`` file, nested or dotted
        (``{"beta1": {"m2": 300}}`` or ``{"beta1.m2": 300}``).
    **overrides
        The same as ``params``, as keywords (``restitution=0.75``,
        ``critical_state={"friction": 0.4}``).

    Examples
    --------
    >>> m = Model("stress-coefficient", preset="table-6.3")
    >>> round(m.state(0.8, 1.0)["mu"], 4) > 0
    True
    """

    def __init__(
        self,
        kind: str,
        preset: str,
        *,
        density: float = 1095.0,
        diameter: float = 0.04,
        params: Optional[Mapping[str, Any]] = None,
        **overrides: Any,
    ) -> None:
        merged = _nest({**(params or {}), **overrides})
        self._native = _granflow.Model(kind, preset, json.dumps(_plain(merged)), float(density), float(diameter))

    def __repr__(self) -> str:
        return (
            f"Model({self.kind!r}, preset={self.preset!r}, density={self.density}, "
            f"diameter={self.diameter})"
        )

    @property
    def kind(self) -> str:
        """Model name."""
        return self._native.kind

    @property
    def preset(self) -> str:
        """Preset name."""
        return self._native.preset

    @property
    def source(self) -> str:
        """Where the preset's numbers come from (table and paper)."""
        return self._native.source

    @property
    def density(self) -> float:
        """Particle density ρ, kg/m³."""
        return self._native.density

    @property
    def diameter(self) -> float:
        """Particle diameter d, m."""
        return self._native.diameter

    @property
    def min_void_ratio(self) -> float:
        """The smallest void ratio the model accepts, e_m = (1 − v_s^m)/v_s^m."""
        return self._native.min_void_ratio

    def state(self, void_ratio: float, shear_velocity: float) -> Dict[str, Any]:
        """One homogeneous steady shear state at (e, γ̇d).

        Parameters
        ----------
        void_ratio : float
            Void ratio e.
        shear_velocity : float
            Characteristic shear velocity γ̇d, m/s.

        Returns
        -------
        dict
            The keys of ``granflow state --json``: ``sigma_z``, ``tau_xz``, ``mu``, ``T``, ``I``,
            ``inverse_savage_number``, ``regime``, the frictional and collisional parts, ``F1``,
            ``e_cs``, ``beta1``–``beta3`` (stress-coefficient model), ``notes``, and the inputs.

        Raises
        ------
        ValueError
            For an invalid state (e below e_m, γ̇d ≤ 0, …), with the model's message.
        """
        return json.loads(self._native.state_json(float(void_ratio), float(shear_velocity)))

    def states(self, void_ratio: Any, shear_velocity: Any) -> Dict[str, Any]:
        """States over arrays of e and γ̇d, broadcast together (NumPy rules).

        Invalid states do not raise: their values are NaN, ``valid`` is False and ``note`` says
        why. The evaluation runs in Rust with the GIL released.

        Returns
        -------
        dict
            Float arrays of the broadcast shape for each name in :data:`STATE_ARRAYS`
            (``sigma_z``, ``tau_xz``, ``mu``, ``T``, ``I``, …, NaN where a model does not define a
            quantity), ``valid`` (bool array), ``regime`` and ``note`` (object arrays of str),
            ``void_ratio`` and ``shear_velocity`` (the broadcast inputs).
        """
        e, gd = np.broadcast_arrays(np.asarray(void_ratio, dtype=float), np.asarray(shear_velocity, dtype=float))
        shape = e.shape
        raw = self._native.states(np.ascontiguousarray(e.ravel()), np.ascontiguousarray(gd.ravel()))
        out: Dict[str, Any] = {"void_ratio": e.copy(), "shear_velocity": gd.copy()}
        for key, value in raw.items():
            arr = np.asarray(value, dtype=object) if key in ("regime", "note") else np.asarray(value)
            out[key] = arr.reshape(shape)
        return out

    def void_ratio_at_stress(self, sigma_z: float, shear_velocity: float) -> Dict[str, Any]:
        """The state of a stress-controlled test: the void ratio e at σz (Pa) and γ̇d (m/s).

        Returns the state dict (as :meth:`state`, with ``e`` the solution) and
        ``other_void_ratios``: other branches with the same σz, if any.
        """
        return json.loads(self._native.void_ratio_at_stress(float(sigma_z), float(shear_velocity)))

    def shear_velocity_at_stress(self, void_ratio: float, sigma_z: float) -> Dict[str, Any]:
        """The shear velocity γ̇d at void ratio e that gives σz (Pa); the state dict with
        ``other_shear_velocities``."""
        return json.loads(self._native.shear_velocity_at_stress(float(void_ratio), float(sigma_z)))

    def avalanche(self, mean_velocity: float, void_ratio: float = 0.995, gravity: float = 9.81) -> Dict[str, Any]:
        """The flow depth at which an avalanche of these particles flowing at mean velocity ū
        (m/s) is in this model's state at void ratio e (thesis Ch. 4, Eq. 4.1–4.2), as
        ``granflow relevance``: ``flow_depth`` (m), ``shear_rate``, ``shear_velocity``,
        ``sigma_z``, ``tau_xz``, ``friction_coefficient``, ``inertial_number``,
        ``inverse_savage``, ``solid_fraction``, ``regime``."""
        return json.loads(self._native.avalanche(float(void_ratio), float(mean_velocity), float(gravity)))


def framework(
    models: Union[str, Sequence[str]],
    preset: str,
    void_ratio: Any,
    shear_velocity: Any,
    *,
    density: float = 1095.0,
    diameter: float = 0.04,
    params: Optional[Mapping[str, Any]] = None,
) -> Dict[str, Dict[str, Any]]:
    """The grid of ``granflow framework``: every model's states at every (γ̇d, e).

    Parameters
    ----------
    models : str or sequence of str
        Model names (a comma-separated string is accepted, as on the command line).
    preset, density, diameter, params
        As for :class:`Model`.
    void_ratio, shear_velocity : array_like
        1-D axes; the result arrays have shape ``(len(shear_velocity), len(void_ratio))``.

    Returns
    -------
    dict
        Model name → the dict of :meth:`Model.states` on the grid (the four planes of thesis
        Figs. 5.1–5.6 are ``e`` against ``sigma_z``, ``mu``, ``I`` and ``inverse_savage_number``).
    """
    names = models.split(",") if isinstance(models, str) else list(models)
    e = np.asarray(void_ratio, dtype=float).ravel()
    gd = np.asarray(shear_velocity, dtype=float).ravel()
    out = {}
    for name in names:
        m = Model(name.strip(), preset, density=density, diameter=diameter, params=params)
        out[m.kind] = m.states(e[None, :], gd[:, None])
    return out


def _frame(columns: Mapping[str, Any]) -> Any:
    try:
        import pandas as pd
    except ImportError as err:  # pandas is optional
        raise ImportError("this needs pandas (pip install pandas); the dict of arrays needs nothing") from err
    return pd.DataFrame({k: np.asarray(v) for k, v in columns.items()})


@dataclasses.dataclass
class InclineResult:
    """The result of :func:`incline`.

    Attributes
    ----------
    summary : dict
        The keys of ``summary.json`` of ``granflow incline`` (``converged``, ``iterations``,
        ``residual_max`` = R1, ``slip_velocity_hat``, ``surface_velocity_hat``, …).
    profile : dict or None
        Arrays of ``profile.csv``'s columns (``Z``, ``v_s``, ``u_hat``, ``T_hat``, ``F1``,
        ``beta1``–``beta3``, ``regime`` and the SI columns); None when the solve did not converge.
    """

    summary: Dict[str, Any]
    profile: Optional[Dict[str, Any]]

    def profile_frame(self) -> Any:
        """The profile as a pandas DataFrame (needs pandas)."""
        if self.profile is None:
            raise ValueError("the solve did not converge: no profile (see summary['message'])")
        return _frame(self.profile)


def incline(
    config: ConfigLike,
    *,
    set: Optional[Mapping[str, Any]] = None,
    guess: Optional[Mapping[str, Any]] = None,
    check: bool = True,
) -> InclineResult:
    """Steady fully developed inclined flow (thesis Sec. 6.4), as ``granflow incline``.

    Parameters
    ----------
    config : path or dict
        A TOML file of ``granflow incline`` (``examples/incline/table-6.5.toml``) or a dict with
        its tables (``{"rheology": {...}, "geometry": {...}, "boundary": {...}}``).
    set : dict, optional
        Overrides by dotted key, as ``--set`` (``{"geometry.angle_deg": 24}``).
    guess : dict, optional
        An initial guess: arrays ``Z``, ``v_s``, ``u_hat`` and, for kinetic models, ``T_hat``.
    check : bool, optional
        Raise ``RuntimeError`` when the solve does not converge (default); with False, return
        the result with ``profile=None`` and the diagnostic in ``summary``.
    """
    text, fmt, source = _config(config)
    guess_plain = None
    if guess is not None:
        # Only the unknowns of the problem; a solved profile's other columns are ignored.
        guess_plain = {k: np.asarray(guess[k], dtype=float).tolist() for k in ("Z", "v_s", "u_hat", "T_hat") if k in guess}
    summary_json, profile = _granflow.incline(text, fmt, source, _assignments(set), guess_plain)
    summary = json.loads(summary_json)
    if profile is not None:
        profile = {k: (np.asarray(v, dtype=object) if k == "regime" else v) for k, v in profile.items()}
    if check and not summary["converged"]:
        raise RuntimeError(
            f"no converged solution: outcome `{summary['outcome']}` after {summary['iterations']} iterations, "
            f"R1 = {summary['residual_max']:.3e}: {summary.get('message')}"
        )
    return InclineResult(summary=summary, profile=profile)


#: The native plane-shear cell, for stepping by hand: ``PlaneShearCell(text, format, source,
#: sets, threads)``, ``advance(n)``, ``finished``, ``progress()``, ``summary_json()``,
#: ``timeseries()``, ``profiles()``, ``save_checkpoint(path)``, ``PlaneShearCell.from_checkpoint(path, threads)``.
PlaneShearCell = _granflow.PlaneShear


@dataclasses.dataclass
class PlaneShearResult:
    """The result of :func:`plane_shear`.

    Attributes
    ----------
    summary : dict
        The keys of ``summary.json`` of ``granflow dem plane-shear`` (every averaged quantity
        ``x`` with its standard error ``x_err``), plus ``wall_seconds`` and ``threads``.
    timeseries : dict
        Arrays of ``timeseries.csv``'s columns (``time``, ``shear_time``, ``phase``, …).
    profiles : dict
        Arrays of ``profiles.csv``'s columns (``z``, ``solid_fraction``, ``mean_velocity_x``, …).
    """

    summary: Dict[str, Any]
    timeseries: Dict[str, Any]
    profiles: Dict[str, Any]

    def timeseries_frame(self) -> Any:
        """The time series as a pandas DataFrame (needs pandas)."""
        return _frame(self.timeseries)

    def profiles_frame(self) -> Any:
        """The profiles as a pandas DataFrame (needs pandas)."""
        return _frame(self.profiles)


def _progress_bar(total: int, enabled: bool) -> Any:
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit="step", dynamic_ncols=True)


def plane_shear(
    config: ConfigLike,
    *,
    set: Optional[Mapping[str, Any]] = None,
    threads: int = 1,
    progress: bool = True,
    checkpoint: Optional[Union[str, "os.PathLike[str]"]] = None,
    resume: bool = False,
    checkpoint_every: int = 50_000,
    chunk_steps: int = 2_000,
) -> PlaneShearResult:
    """The plane-shear cell of thesis Sec. 3.2 to a measured steady state, as ``granflow dem
    plane-shear``.

    The engine runs in Rust with the GIL released, ``chunk_steps`` steps at a time; between
    chunks a tqdm bar (when tqdm is installed and ``progress``) is updated and Ctrl-C is seen.

    Parameters
    ----------
    config : path or dict
        A plane-shear TOML (``examples/dem/table-3.2-C.toml``) or a dict of its tables.
    set : dict, optional
        Overrides by dotted key (``{"shear.bottom_velocity": 5}``).
    threads : int, optional
        Worker threads (0 = all cores); results do not depend on it.
    progress : bool, optional
        Show a tqdm progress bar if tqdm is installed.
    checkpoint : path, optional
        Where to keep a checkpoint every ``checkpoint_every`` steps and at the end (the same
        format as the command-line tool's ``checkpoint.bin``).
    resume : bool, optional
        Continue from ``checkpoint`` when it exists.
    """
    if chunk_steps < 1 or checkpoint_every < 0:
        raise ValueError("chunk_steps must be ≥ 1 and checkpoint_every ≥ 0")
    text, fmt, source = _config(config)
    if resume and checkpoint is not None and os.path.exists(checkpoint):
        cell = PlaneShearCell.from_checkpoint(os.fspath(checkpoint), threads)
    else:
        cell = PlaneShearCell(text, fmt, source, _assignments(set), threads)
    wall = _run_cell(cell, progress, checkpoint, checkpoint_every, chunk_steps)
    summary = json.loads(cell.summary_json())
    summary["wall_seconds"] = wall
    summary["threads"] = threads
    ts = dict(cell.timeseries())
    ts["phase"] = np.asarray(ts["phase"], dtype=object)
    return PlaneShearResult(summary=summary, timeseries=ts, profiles=dict(cell.profiles()))


#: The native inclined chute, for stepping by hand (the same methods as :data:`PlaneShearCell`).
ChuteCell = _granflow.Chute


@dataclasses.dataclass
class ChuteResult:
    """The result of :func:`chute`.

    Attributes
    ----------
    summary : dict
        The keys of ``summary.json`` of ``granflow dem chute`` (``steady_state_found``,
        ``outcome``, ``depth_ratio``, ``slip_velocity_hat`` with ``slip_velocity_hat_err``, …).
    profile : dict
        Arrays of ``profile.csv``'s columns: ``Z``, ``v_s``, ``u_hat``, ``T_hat``, ``T_own_hat``
        (each with ``_err``; Eq. 6.22j, so that they can be set beside :func:`incline`), then the
        SI columns ``z_m``, ``u_m_per_s``, ``T_m2_per_s2``, ``T_own_m2_per_s2`` (with ``_err``) —
        the columns of ``profile.csv``.
    timeseries : dict
        The records (``time``, ``flow_time``, ``mean_velocity``, ``kinetic_energy``, …).
    """

    summary: Dict[str, Any]
    profile: Dict[str, Any]
    timeseries: Dict[str, Any]

    def profile_frame(self) -> Any:
        """The profile as a pandas DataFrame (needs pandas)."""
        return _frame(self.profile)


def _run_cell(cell: Any, progress: bool, checkpoint: Any, checkpoint_every: int, chunk_steps: int) -> float:
    """Advances a native cell to its end with a progress bar and checkpoints; returns seconds."""
    import time

    start = time.perf_counter()
    phase, step, total, _ = cell.progress()
    bar = _progress_bar(total, progress)
    last_checkpoint = step
    try:
        while not cell.finished:
            cell.advance(chunk_steps)
            phase, step, total, t = cell.progress()
            if bar is not None:
                bar.total = total
                bar.n = step
                bar.set_description(phase if t < 0 else f"{phase} {t:.3f} s")
                bar.refresh()
            if checkpoint is not None and checkpoint_every and step - last_checkpoint >= checkpoint_every:
                cell.save_checkpoint(os.fspath(checkpoint))
                last_checkpoint = step
    finally:
        if bar is not None:
            bar.close()
    if checkpoint is not None:
        cell.save_checkpoint(os.fspath(checkpoint))
    return time.perf_counter() - start


def chute(
    config: ConfigLike,
    *,
    set: Optional[Mapping[str, Any]] = None,
    threads: int = 1,
    progress: bool = True,
    checkpoint: Optional[Union[str, "os.PathLike[str]"]] = None,
    resume: bool = False,
    checkpoint_every: int = 100_000,
    chunk_steps: int = 2_000,
) -> ChuteResult:
    """The inclined chute of thesis Sec. 3.4 to a steady flow, as ``granflow dem chute``.

    The run ends at a measured steady state, when the flow stops, or at
    ``measure.max_flow_time`` (then ``summary["steady_state_found"]`` is False and
    ``summary["outcome"]`` says ``accelerating`` or ``unsteady``). Parameters as for
    :func:`plane_shear`; the config is a chute TOML (``examples/dem/chute/table-6.5.toml``) or a
    dict of its tables.
    """
    if chunk_steps < 1 or checkpoint_every < 0:
        raise ValueError("chunk_steps must be ≥ 1 and checkpoint_every ≥ 0")
    text, fmt, source = _config(config)
    if resume and checkpoint is not None and os.path.exists(checkpoint):
        cell = ChuteCell.from_checkpoint(os.fspath(checkpoint), threads)
    else:
        cell = ChuteCell(text, fmt, source, _assignments(set), threads)
    wall = _run_cell(cell, progress, checkpoint, checkpoint_every, chunk_steps)
    summary: Dict[str, Any] = json.loads(cell.flat_summary_json())
    summary["wall_seconds"] = wall
    summary["threads"] = threads
    profile = dict(cell.profile())
    ts_cols = dict(cell.timeseries())
    ts_cols["phase"] = np.asarray(ts_cols["phase"], dtype=object)
    return ChuteResult(summary=summary, profile=profile, timeseries=ts_cols)
