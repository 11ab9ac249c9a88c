"""granflow: dry granular flow from quasi-static to collisional, from Python.

The constitutive models of the thesis *High Stress Flow Behaviour and Constitutive Modeling of
Dry Granular Materials* (Ch. 6), the steady inclined-flow solver (Sec. 6.4), the DEM cells
(Sec. 3.2, 3.4), the critical-state framework and model parameters fitted to DEM points (Ch. 5,
Sec. 6.3) and the points of experiment campaigns. Every function is a thin layer over the Rust
library types that the ``granflow`` command-line tool uses, so both give the same numbers for the
same inputs; configs have the same keys as the tool's TOML files (docs/configuration.md of the
repository).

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
    "RingShearCell",
    "RingShearResult",
    "ring_shear",
    "campaign_points",
    "chute",
    "fit_framework",
    "fit_model",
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
    params : dict, str or path, optional
        Parameter overrides with the keys of a ``--params`` file, nested or dotted
        (``{"beta1": {"m2": 300}}`` or ``{"beta1.m2": 300}``), or such a TOML file: its text (a
        ``str`` with a line break or ``=``, e.g. the ``params_toml`` of :func:`fit_model`) or
        its path.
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
        params: Union[Mapping[str, Any], str, "os.PathLike[str]", None] = None,
        **overrides: Any,
    ) -> None:
        base, _ = _params(params)
        merged = _nest(base)
        for key, value in _nest(overrides).items():
            if isinstance(value, dict) and isinstance(merged.get(key), dict):
                merged[key] = {**merged[key], **value}
            else:
                merged[key] = value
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
    cell, wall = _run_new_or_resumed(
        PlaneShearCell, config, set, threads, progress, checkpoint, resume, checkpoint_every, chunk_steps
    )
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


def _run_new_or_resumed(
    cls: Any,
    config: Any,
    set: Any,
    threads: int,
    progress: bool,
    checkpoint: Any,
    resume: bool,
    checkpoint_every: int,
    chunk_steps: int,
) -> tuple:
    """(cell, seconds): a native cell of class ``cls`` built from ``config`` (or restored from
    ``checkpoint`` with ``resume``), run to its end by :func:`_run_cell`."""
    if chunk_steps < 1 or checkpoint_every < 0:
        raise ValueError("chunk_steps must be ≥ 1 and checkpoint_every ≥ 0")
    text, fmt, source = _config(config)
    if resume and checkpoint is not None and os.path.exists(checkpoint):
        cell = cls.from_checkpoint(os.fspath(checkpoint), threads)
    else:
        cell = cls(text, fmt, source, _assignments(set), threads)
    return cell, _run_cell(cell, progress, checkpoint, checkpoint_every, chunk_steps)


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
    cell, wall = _run_new_or_resumed(
        ChuteCell, config, set, threads, progress, checkpoint, resume, checkpoint_every, chunk_steps
    )
    summary: Dict[str, Any] = json.loads(cell.flat_summary_json())
    summary["wall_seconds"] = wall
    summary["threads"] = threads
    profile = dict(cell.profile())
    ts_cols = dict(cell.timeseries())
    ts_cols["phase"] = np.asarray(ts_cols["phase"], dtype=object)
    return ChuteResult(summary=summary, profile=profile, timeseries=ts_cols)


#: The native ring shear cell, for stepping by hand (the same methods as :data:`PlaneShearCell`).
RingShearCell = _granflow.RingShear


@dataclasses.dataclass
class RingShearResult:
    """The result of :func:`ring_shear`.

    Attributes
    ----------
    summary : dict
        The keys of ``summary.json`` of ``granflow dem ring-shear`` (``void_ratio``, ``sigma_z``,
        ``tau_xz``, ``tau_xz_bottom``, ``mu``, ``shear_rate``, ``inverse_savage``, each with
        ``_err``; ``particles``, ``clumps``, ``steady_state_found``, …).
    timeseries : dict
        The records (``time``, ``shear_time``, ``angular_velocity``, ``phase`` and the
        observables of ``timeseries.csv``).
    vertical_profile : dict
        Arrays of ``profiles.csv`` (``z`` in m, ``solid_fraction``, ``angular_velocity``, …).
    radial_profile : dict
        Arrays of ``profiles_radial.csv`` (``r`` in m, …, the local ``shear_rate``).
    """

    summary: Dict[str, Any]
    timeseries: Dict[str, Any]
    vertical_profile: Dict[str, Any]
    radial_profile: Dict[str, Any]


def ring_shear(
    config: ConfigLike,
    *,
    set: Optional[Mapping[str, Any]] = None,
    threads: int = 1,
    progress: bool = True,
    checkpoint: Optional[Union[str, "os.PathLike[str]"]] = None,
    resume: bool = False,
    checkpoint_every: int = 100_000,
    chunk_steps: int = 2_000,
) -> RingShearResult:
    """The ring shear cell of thesis Sec. 3.3 (or, with ``cell.inner_radius = 0``, the
    cylindrical cell of Sec. 5.3.1) to a measured steady state, as ``granflow dem ring-shear``.

    Parameters as for :func:`plane_shear`; the config is a ring-shear TOML
    (``examples/dem/ring-shear/table-3.3-1.toml``; with a ``[clumps]`` table the thesis's angular
    particles, ``table-5.1-1.toml``) or a dict of its tables.
    """
    cell, wall = _run_new_or_resumed(
        RingShearCell, config, set, threads, progress, checkpoint, resume, checkpoint_every, chunk_steps
    )
    summary: Dict[str, Any] = json.loads(cell.summary_json())
    summary["wall_seconds"] = wall
    summary["threads"] = threads
    ts = dict(cell.timeseries())
    ts["phase"] = np.asarray(ts["phase"], dtype=object)
    return RingShearResult(
        summary=summary,
        timeseries=ts,
        vertical_profile=dict(cell.vertical_profile()),
        radial_profile=dict(cell.radial_profile()),
    )


# ---------------------------------------------------------------------------------------------
# Fits and campaigns


#: A file path (a str or an ``os.PathLike``).
PathLike = Union[str, "os.PathLike[str]"]


def _text_or_path(value: Any, what: str, toml: bool) -> tuple:
    """(text, source) of ``value``: text given as a str, or a file's text and path.

    An ``os.PathLike`` is a path. A ``str`` that holds a line break is the text itself (a table
    or a TOML file always has one), as is, for TOML, a one-line ``str`` with ``=`` that names no
    file; any other ``str`` is a path. ``source`` is the path, or None for text.
    """
    if isinstance(value, (bytes, bytearray)):
        raise ValueError(f"{what}: give the text as str or a path, not bytes")
    if isinstance(value, str) and ("\n" in value or (toml and "=" in value and not os.path.exists(value))):
        return value, None
    if not isinstance(value, (str, os.PathLike)):
        raise ValueError(f"{what}: expected the text, a path or (where allowed) a dict, not {type(value).__name__}")
    path = os.fspath(value)
    with open(path, encoding="utf-8") as f:
        return f.read(), str(path)


def _number(name: str, value: Any) -> float:
    """``value`` as a float; a ValueError naming ``name`` when it is not a number."""
    if isinstance(value, (str, bytes)) or value is None:
        raise ValueError(f"{name}: expected a number, not {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, not {value!r}") from None


def _count(name: str, value: Any, upper: int) -> int:
    """``value`` as an int in [0, upper]; a ValueError naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name}: expected a whole number, not {value!r}")
    if not 0 <= int(value) <= upper:
        raise ValueError(f"{name} = {value} is out of range: 0 … {upper}")
    return int(value)


def _keys(name: str, value: Any) -> List[str]:
    """A key or an iterable of keys as a list of str."""
    if value is None:
        return []
    if isinstance(value, str):
        return [value]
    out = list(value)
    for k in out:
        if not isinstance(k, str):
            raise ValueError(f"{name}: expected parameter keys (str), not {k!r}")
    return out


def _params(params: Any) -> tuple:
    """(nested dict, source) of parameter overrides: a dict (nested or dotted keys; source
    ``"params dict"``), or a ``--params`` TOML file given as its text or its path (the
    ``params_toml`` of :func:`fit_model`; source the path or ``"params TOML text"``)."""
    if params is None:
        return {}, None
    if isinstance(params, Mapping):
        return _nest(params), "params dict"
    text, path = _text_or_path(params, "params", toml=True)
    source = path or "params TOML text"
    return json.loads(_granflow.toml_to_json(text, source)), source


_FRAMEWORK = _granflow.FRAMEWORK_DEFAULTS
_FIT = _granflow.FIT_MODEL_DEFAULTS


def fit_framework(
    points: PathLike,
    *,
    quasi_static_inertial_number: float = _FRAMEWORK["quasi_static_inertial_number"],
    kinetic_tolerance: float = _FRAMEWORK["kinetic_tolerance"],
    group_tolerance: float = _FRAMEWORK["group_tolerance"],
    max_solid_fraction: float = _FRAMEWORK["max_solid_fraction"],
    restitution: float = _FRAMEWORK["restitution"],
    strict: bool = False,
) -> Dict[str, Any]:
    """The extended critical-state framework of thesis Ch. 5 fitted to DEM points, as ``granflow
    fit framework`` (docs/fit-framework.md).

    Every point is classified (quasi-static, intermediate, collisional); the CSL (Γ, λ, μcs;
    Eq. 5.1–5.2) is fitted to the quasi-static points, one supercritical state line to each γ̇d
    group and the CIBL (Ω, κ; Eq. 5.3) to the groups' boundary points, with standard errors.
    The fit runs in Rust with the GIL released; nothing is written or drawn.

    Parameters
    ----------
    points : str or path
        A points table (a campaign's ``points.csv``): its text (a ``str`` with a line break) or
        its path. Columns ``void_ratio``, ``sigma_z``, ``tau_xz``, ``shear_velocity``,
        ``diameter``, ``density``, each with an optional ``_err``; rows whose ``status`` is not
        ``done`` are skipped.
    quasi_static_inertial_number : float, optional
        I_qs: points with I = γ̇d √(ρ/σz) below it are quasi-static (da Cruz et al. 2005).
    kinetic_tolerance : float, optional
        A point agrees with kinetic theory when its σz is within a factor (1 + tol) of the
        kinetic-theory σz (and within three standard errors).
    group_tolerance : float, optional
        Points whose γ̇d exceeds a group's smallest by at most this fraction join the group.
    max_solid_fraction, restitution : float, optional
        v_s^m and ε of the kinetic theory of the departure test (thesis Fig. 5.2b, Table 6.1).
    strict : bool, optional
        Raise ``ValueError`` when the CSL, the CIBL or a supercritical line could not be fitted
        (by default they are ``None`` and listed in ``not_fitted``).

    Returns
    -------
    dict
        The keys of ``framework.json``: ``points_file`` (the path, or None for text),
        ``criterion``, ``options``, ``counts``, ``csl`` (``gamma``, ``lambda``, ``mu_cs`` with
        ``_err``, the two line fits; None when not fitted), ``supercritical_lines``,
        ``boundary_points``, ``cibl`` (``omega``, ``kappa`` with ``_err``; or None),
        ``not_fitted`` (``part`` and ``reason``), ``model`` (None) and ``files`` (empty); plus
        ``points``: every point's ``regime``, ``group``, ``inertial_number``,
        ``inverse_savage_number``, ``friction``, ``kinetic`` comparison and ``used`` (the rows
        of the command's ``points.csv``).

    Raises
    ------
    ValueError
        For a bad table (naming the row and column) or option (naming it).
    """
    text, source = _text_or_path(points, "points", toml=False)
    out = _granflow.fit_framework(
        text,
        source,
        _number("quasi_static_inertial_number", quasi_static_inertial_number),
        _number("kinetic_tolerance", kinetic_tolerance),
        _number("group_tolerance", group_tolerance),
        _number("max_solid_fraction", max_solid_fraction),
        _number("restitution", restitution),
        bool(strict),
    )
    return json.loads(out)


def _fixed(fix: Any) -> List[tuple]:
    """``fix`` as (key, value or None): a dict key → value (None: the start value), or keys
    and ``"KEY=VALUE"`` strings (as ``--fix``)."""
    if fix is None:
        return []
    if isinstance(fix, Mapping):
        return [(str(k), None if v is None else _number(f"fix[{k}]", v)) for k, v in fix.items()]
    out = []
    for item in _keys("fix", fix):
        key, sep, value = item.partition("=")
        if sep:
            try:
                number = float(value)
            except ValueError:
                raise ValueError(f"fix {item}: `{value.strip()}` is not a number") from None
            out.append((key.strip(), number))
        else:
            out.append((item.strip(), None))
    return out


def _bounds(bounds: Any) -> List[tuple]:
    """``bounds`` (a dict key → (lower, upper)) as (key, lower, upper)."""
    if bounds is None:
        return []
    if not isinstance(bounds, Mapping):
        raise ValueError("bounds: expected a dict key → (lower, upper)")
    out = []
    for key, pair in bounds.items():
        if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
            raise ValueError(f"bounds[{key}]: expected (lower, upper), not {pair!r}")
        out.append((str(key), _number(f"bounds[{key}] lower", pair[0]), _number(f"bounds[{key}] upper", pair[1])))
    return out


def fit_model(
    points: PathLike,
    model: str,
    *,
    preset: Optional[str] = None,
    params: Any = None,
    fix: Any = None,
    free: Any = None,
    bounds: Optional[Mapping[str, Sequence[float]]] = None,
    reference: Optional[str] = None,
    random_starts: int = _FIT["random_starts"],
    seed: int = _FIT["seed"],
    error_floor: float = _FIT["error_floor"],
    include_unsteady: bool = False,
    formulation: str = "stresses",
) -> Dict[str, Any]:
    """A constitutive model's parameters fitted to DEM points by weighted nonlinear least squares
    (thesis Sec. 6.3), as ``granflow fit model`` (docs/fit-model.md).

    The fit runs in Rust with the GIL released; nothing is written. ``result["params_toml"]`` is
    the text of the command's ``params.toml``: pass it to :class:`Model` as ``params=`` (or save
    it for the command line's ``--params``) to get the fitted model.

    Parameters
    ----------
    points : str or path
        A points table, its text or its path (as for :func:`fit_framework`).
    model : str
        ``"stress-coefficient"``, ``"savage1982"``, ``"savage1998"``, ``"louge2003"`` or ``"mu-i"``.
    preset : str, optional
        Start values and reference set (default: ``table-6.3`` for stress-coefficient,
        ``table-6.1`` for savage1982 and louge2003, ``table-6.2`` for savage1998, ``jop-2006``
        for mu-i).
    params : dict, str or path, optional
        Start values overriding the preset: a dict (nested or dotted keys) or a ``--params``
        TOML file (its text or path, e.g. an earlier fit's ``params_toml``). The reference stays
        the preset.
    fix : dict or sequence of str, optional
        Parameters to fix: ``{"critical_state.gamma": 0.85}`` (a value of None fixes it at its
        start value), or keys and ``"KEY=VALUE"`` strings as ``--fix``.
    free : str or sequence of str, optional
        Parameters to free that the model fixes by default (``critical_state.lambda``, ``beta1.m1``).
    bounds : dict, optional
        Bounds of free parameters, ``{"restitution": (0.5, 0.95)}`` (within the physical range).
    reference : str, optional
        Preset compared with the fit on the same points, or ``"none"`` (default: ``preset``).
    random_starts : int, optional
        Random starts (fixed seed) beyond the start set and the other presets.
    seed : int, optional
        Seed of the random starts.
    error_floor : float, optional
        Relative error floor added in quadrature to every point's standard errors.
    include_unsteady : bool, optional
        Also fit points whose drift test found no steady state (skipped by default).
    formulation : str, optional
        ``"stresses"`` (ln σz and ln τxz at the measured e and γ̇d, the default) or
        ``"void-ratio-friction"`` (e and ln μ at the measured σz and γ̇d, for stress-controlled
        points whose e hardly moves with σz), as ``--formulation``.

    Returns
    -------
    dict
        The keys of ``fit.json``: ``command``, ``points_file`` (the path, or None for text),
        ``model``, ``preset``, ``params`` (where the start values came from, or None),
        ``skipped_unsteady_points``, ``relative_error_floor``, ``points``, ``residuals``,
        ``free_parameters``, ``residual_variance``, ``parameters`` (each ``key``, ``value``,
        ``standard_error``, ``free``, ``at_bound``, ``start``, ``reference``, …),
        ``correlation_keys``, ``correlation``, ``fit`` and ``reference`` (RMS relative errors),
        ``reference_name``, ``starts``, ``reweightings``, ``notes``, ``parameter_set``,
        ``point_residuals``, ``files`` (empty); plus ``params_toml``.

    Raises
    ------
    ValueError
        For a bad table, model, preset, parameter key or bound (naming it).
    RuntimeError
        When no start could be evaluated or the fit found no minimum.
    """
    text, source = _text_or_path(points, "points", toml=False)
    params_json = None
    start, params_source = _params(params)
    if params is not None:
        params_json = json.dumps(_plain(start))
    out = _granflow.fit_model(
        text,
        source,
        str(model),
        None if preset is None else str(preset),
        params_json,
        params_source,
        _fixed(fix),
        _keys("free", free),
        _bounds(bounds),
        None if reference is None else str(reference),
        _count("random_starts", random_starts, 100_000),
        _count("seed", seed, 2**64 - 1),
        _number("error_floor", error_floor),
        bool(include_unsteady),
        str(formulation),
    )
    return json.loads(out)


def campaign_points(
    campaign: ConfigLike,
    base_dir: Optional[PathLike] = None,
) -> List[Dict[str, Any]]:
    """The points of a campaign, each with its full cell config, as ``granflow campaign``
    expands them before it runs anything (docs/campaigns.md).

    Parameters
    ----------
    campaign : str, path or dict
        A campaign file: its path, its TOML text (a ``str`` with a line break) or a dict of its
        tables (``{"campaign": {...}, "base": {...}, "axis": [{"key": ..., "values": [...]}]}``).
    base_dir : path, optional
        The folder ``campaign.base_config`` is relative to (default: the campaign file's folder;
        for text or a dict, the current directory).

    Returns
    -------
    list of dict
        One dict a point, in campaign order: ``name`` (``p0000``, …), ``index``, ``series`` (the
        ``[[series]]`` name or None), ``chain``, ``starts_from`` (the index of the point a stepped
        point continues from, or None), ``settings`` (axis key → value, in axis order), ``cell``
        (``"plane-shear"`` or ``"chute"``) and ``config``: the point's full config (base_config,
        then ``[base]``, the series's base and the axis values) as a dict, checked against the
        cell's schema. Run a point with ``plane_shear(point["config"])`` (or :func:`chute`), or
        step it by hand with ``PlaneShearCell(json.dumps(point["config"]), "json", point["name"],
        [], threads)``.

    Raises
    ------
    ValueError
        For a bad campaign or point config, naming the key (and the point).
    """
    if isinstance(campaign, Mapping):
        text, fmt, source, folder = json.dumps(_plain(_nest(campaign))), "json", "campaign dict", os.getcwd()
    else:
        text, path = _text_or_path(campaign, "campaign", toml=True)
        fmt = "toml"
        source = path or "campaign TOML text"
        folder = os.path.dirname(os.path.abspath(path)) if path is not None else os.getcwd()
    if base_dir is not None:
        folder = os.fspath(base_dir)
    points = json.loads(_granflow.campaign_points(text, fmt, source, folder))
    for p in points:
        p["settings"] = {k: v for k, v in p["settings"]}
    return points
