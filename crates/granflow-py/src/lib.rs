//! The native part of the `granflow` Python package (`granflow._granflow`): thin wrappers over
//! the library types the command-line tool uses, so that the two give the same numbers.
//!
//! - `Model`: a constitutive model from a preset and parameter overrides
//!   (`granflow_rheology::patch::patched_preset`); one state as the JSON of `granflow state
//!   --json` (the same `StateRecord`), many states as NumPy arrays with the GIL released, the
//!   inverses of shear tests and the avalanche state of thesis Ch. 4.
//! - `incline`: the steady inclined-flow solver of thesis Sec. 6.4 from a config table (the
//!   schema of `granflow incline`), returning the summary (`InclineSummary`) and the profile
//!   columns.
//! - `PlaneShear`: the plane-shear cell of thesis Sec. 3.2 (the schema of `granflow dem
//!   plane-shear`), advanced in chunks with the GIL released so that Python can report progress,
//!   with checkpoints that the command-line tool can resume and the other way round; `Chute`,
//!   the inclined chute of thesis Sec. 3.4, the same way.
//! - `fit_framework` and `fit_model`: the extended critical-state framework and a model's
//!   parameters fitted to a points table (`granflow_fit`, the schema of `granflow fit framework`
//!   and `granflow fit model`), returning the JSON of `framework.json` and `fit.json`.
//! - `campaign_points`: a campaign file expanded to its points, each with its full cell config
//!   (`granflow_campaign`, as `granflow campaign` writes `points/<name>.toml`).
//!
//! Configs cross the boundary as JSON text (a dict) or TOML text (a file), read by
//! `granflow-config` into the library schema; structured results cross as JSON text that the
//! Python layer turns into dicts, and arrays as NumPy arrays. The Python layer
//! (`python/granflow/__init__.py`) adds broadcasting, progress bars and pandas.

use std::path::PathBuf;

use granflow_cells::plane_shear::{Observables, PlaneShearCell, PlaneShearConfig};
use granflow_incline::{GuessProfile, InclineConfig, InclineSummary};
use granflow_rheology::patch::patched_preset;
use granflow_rheology::record::StateJson;
use granflow_rheology::relevance::Avalanche;
use granflow_rheology::{
    ModelKind, ParameterPatch, Rheology, StateRecord, inertial_number, inverse_savage_number,
};
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A bad input: a Python `ValueError` carrying the library's message.
fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Reads a config table from text: `format` is `"toml"` (a file's text; `source` its path) or
/// `"json"` (a dict), then applies the `KEY=VALUE` overrides and reads the schema `T`.
fn read_schema<T: serde::de::DeserializeOwned>(
    text: &str,
    format: &str,
    source: &str,
    sets: &[String],
) -> PyResult<T> {
    let mut table = match format {
        "toml" => granflow_config::parse_toml(text, source),
        "json" => granflow_config::table_from_json(text, source),
        other => return Err(value_error(format!("config format `{other}`: expected `toml` or `json`"))),
    }
    .map_err(value_error)?;
    granflow_config::apply_sets(&mut table, sets).map_err(value_error)?;
    let shown =
        if sets.is_empty() { source.to_string() } else { format!("{source} with set {}", sets.join(", ")) };
    granflow_config::from_table(table, &shown).map_err(value_error)
}

fn to_json(value: &impl serde::Serialize) -> PyResult<String> {
    serde_json::to_string(value).map_err(|e| PyRuntimeError::new_err(format!("serialising a result: {e}")))
}

fn check_positive(name: &str, value: f64, unit: &str) -> PyResult<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(value_error(format!("{name} = {value} is outside its valid range (0, ∞) {unit}")))
    }
}

/// A constitutive model with its parameters, density and diameter.
#[pyclass(module = "granflow._granflow", frozen)]
struct Model {
    model: Rheology,
    kind: ModelKind,
    preset: String,
    source: String,
    density: f64,
    diameter: f64,
}

/// Quantities `states` returns as arrays, in this order (NaN where a state lacks one).
const STATE_ARRAYS: [&str; 17] = [
    "sigma_z",
    "tau_xz",
    "mu",
    "T",
    "I",
    "inverse_savage_number",
    "collisional_share",
    "sigma_z_frictional",
    "sigma_z_collisional",
    "tau_xz_frictional",
    "tau_xz_collisional",
    "F1",
    "e_cs",
    "beta1",
    "beta2",
    "beta3",
    "shear_rate",
];

impl Model {
    fn json(&self, record: &StateRecord) -> PyResult<String> {
        to_json(&StateJson {
            record,
            preset: &self.preset,
            source: &self.source,
            density: self.density,
            diameter: self.diameter,
        })
    }

    /// The values of `STATE_ARRAYS` at (e, γ̇d) (NaN where undefined), the regime (empty
    /// when invalid) and the error or the flags.
    fn row(&self, e: f64, gd: f64) -> ([f64; 17], &'static str, String) {
        let nan = f64::NAN;
        match self.model.state(e, gd, self.density) {
            Err(err) => {
                let mut v = [nan; 17];
                v[16] = gd / self.diameter;
                (v, "", format!("invalid state: {err}"))
            }
            Ok(s) => {
                let c = s.coefficients.as_ref();
                let v = [
                    s.sigma_z,
                    s.tau_xz,
                    s.friction_coefficient(),
                    s.granular_temperature.unwrap_or(nan),
                    inertial_number(gd, self.density, s.sigma_z),
                    inverse_savage_number(gd, self.density, s.sigma_z),
                    s.collisional_share().unwrap_or(nan),
                    s.frictional_normal_stress.unwrap_or(nan),
                    s.collisional_normal_stress.unwrap_or(nan),
                    s.frictional_shear_stress.unwrap_or(nan),
                    s.collisional_shear_stress.unwrap_or(nan),
                    c.map_or(nan, |c| c.collisional_fraction),
                    c.map_or(nan, |c| c.critical_void_ratio),
                    c.map_or(nan, |c| c.beta1),
                    c.map_or(nan, |c| c.beta2),
                    c.map_or(nan, |c| c.beta3),
                    gd / self.diameter,
                ];
                let flags = self.model.flags(&s);
                let note = if flags.is_empty() {
                    String::new()
                } else {
                    flags.iter().map(ToString::to_string).collect::<Vec<_>>().join("; ")
                };
                (v, s.regime.as_str(), note)
            }
        }
    }

    fn filled(&self, e: f64, gd: f64, state: &granflow_rheology::ModelState<f64>) -> StateRecord {
        let mut rec = StateRecord::empty(self.kind, e, gd, self.diameter);
        rec.fill(&self.model, state, self.density);
        rec
    }
}

#[pymethods]
impl Model {
    /// Builds `kind` from `preset` with the parameter overrides `params_json` (a JSON object
    /// with the keys of a `--params` file), for particles of `density` (kg/m³) and `diameter` (m).
    #[new]
    fn new(kind: &str, preset: &str, params_json: &str, density: f64, diameter: f64) -> PyResult<Self> {
        let kind: ModelKind = kind.parse().map_err(value_error)?;
        check_positive("density", density, "kg/m³")?;
        check_positive("diameter", diameter, "m")?;
        let patch: ParameterPatch = read_schema(params_json, "json", "params", &[])?;
        let set = patched_preset(preset, &patch).map_err(value_error)?;
        let model = set
            .build(kind)
            .map_err(|e| value_error(format!("building model {kind} from preset {preset}: {e}")))?;
        Ok(Model {
            model,
            kind,
            preset: preset.to_string(),
            source: set.source.to_string(),
            density,
            diameter,
        })
    }

    /// Model name (as the CLI spells it).
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind.name()
    }

    /// Preset name.
    #[getter]
    fn preset(&self) -> &str {
        &self.preset
    }

    /// Where the preset's numbers come from.
    #[getter]
    fn source(&self) -> &str {
        &self.source
    }

    /// Particle density ρ, kg/m³.
    #[getter]
    fn density(&self) -> f64 {
        self.density
    }

    /// Particle diameter d, m.
    #[getter]
    fn diameter(&self) -> f64 {
        self.diameter
    }

    /// The smallest void ratio the model accepts, e_m.
    #[getter]
    fn min_void_ratio(&self) -> f64 {
        self.model.min_void_ratio()
    }

    /// One state at (e, γ̇d) as the JSON text of `granflow state --json`; a ValueError for an
    /// invalid state.
    fn state_json(&self, void_ratio: f64, shear_velocity: f64) -> PyResult<String> {
        let s = self.model.state(void_ratio, shear_velocity, self.density).map_err(|e| {
            value_error(format!("{} at e = {void_ratio}, γ̇d = {shear_velocity} m/s: {e}", self.kind))
        })?;
        self.json(&self.filled(void_ratio, shear_velocity, &s))
    }

    /// States at the pairs (e[k], γ̇d[k]) of two 1-D arrays of one length, with the GIL
    /// released: a dict of float arrays (`STATE_ARRAYS`, NaN where undefined or invalid),
    /// `valid` (bool), `regime` (list of str, empty for invalid states) and `note` (list of
    /// str: why a state is invalid, or the flags raised on a valid one).
    fn states<'py>(
        &self,
        py: Python<'py>,
        void_ratio: PyReadonlyArray1<'py, f64>,
        shear_velocity: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let e = void_ratio.as_slice().map_err(value_error)?.to_vec();
        let gd = shear_velocity.as_slice().map_err(value_error)?.to_vec();
        if e.len() != gd.len() {
            return Err(value_error(format!(
                "void_ratio has {} values and shear_velocity {}: broadcast them to one shape first",
                e.len(),
                gd.len()
            )));
        }
        // One row per pair, evaluated in parallel chunks (rayon) with the GIL released: the
        // values of a StateRecord without its per-row strings (the notes a record adds for every
        // row of a model are the same for all rows; only errors and flags are kept).
        let rows: Vec<([f64; 17], &'static str, String)> = py.detach(|| {
            use rayon::prelude::*;
            e.par_iter().zip(gd.par_iter()).with_min_len(4096).map(|(&e, &gd)| self.row(e, gd)).collect()
        });
        let out = PyDict::new(py);
        for (k, name) in STATE_ARRAYS.iter().enumerate() {
            let col: Vec<f64> = rows.iter().map(|r| r.0[k]).collect();
            out.set_item(*name, PyArray1::from_vec(py, col))?;
        }
        let valid: Vec<bool> = rows.iter().map(|r| !r.1.is_empty()).collect();
        out.set_item("valid", PyArray1::from_vec(py, valid))?;
        let regime: Vec<&str> = rows.iter().map(|r| r.1).collect();
        out.set_item("regime", regime)?;
        let notes: Vec<&str> = rows.iter().map(|r| r.2.as_str()).collect();
        out.set_item("note", notes)?;
        Ok(out)
    }

    /// The void ratio of a stress-controlled test at σz (Pa) and γ̇d (m/s): JSON of the state
    /// (as `state_json`) with `other_void_ratios` (other branches with the same σz).
    fn void_ratio_at_stress(&self, sigma_z: f64, shear_velocity: f64) -> PyResult<String> {
        check_positive("sigma_z", sigma_z, "Pa")?;
        let sol = self
            .model
            .void_ratio_at_stress(sigma_z, shear_velocity, self.density)
            .map_err(|e| value_error(format!("solving for the void ratio: {e}")))?;
        let rec = self.filled(sol.void_ratio, shear_velocity, &sol.state);
        let mut v: serde_json::Value = serde_json::from_str(&self.json(&rec)?).map_err(value_error)?;
        v["other_void_ratios"] = sol.other_void_ratios.into();
        to_json(&v)
    }

    /// The shear velocity at void ratio e that gives σz (Pa): JSON of the state with
    /// `other_shear_velocities`.
    fn shear_velocity_at_stress(&self, void_ratio: f64, sigma_z: f64) -> PyResult<String> {
        check_positive("sigma_z", sigma_z, "Pa")?;
        let sol = self
            .model
            .shear_velocity_at_stress(void_ratio, sigma_z, self.density)
            .map_err(|e| value_error(format!("solving for the shear velocity: {e}")))?;
        let rec = self.filled(void_ratio, sol.shear_velocity, &sol.state);
        let mut v: serde_json::Value = serde_json::from_str(&self.json(&rec)?).map_err(value_error)?;
        v["other_shear_velocities"] = sol.other_shear_velocities.into();
        to_json(&v)
    }

    /// The state of an avalanche of these particles at void ratio e flowing at mean velocity ū
    /// (m/s) under gravity g (m/s²), thesis Eq. 4.1–4.2: JSON of `AvalancheState` (flow depth,
    /// shear rate, stresses, regime).
    fn avalanche(&self, void_ratio: f64, mean_velocity: f64, gravity: f64) -> PyResult<String> {
        let a =
            Avalanche { void_ratio, diameter: self.diameter, density: self.density, mean_velocity, gravity };
        to_json(&a.state(&self.model).map_err(value_error)?)
    }
}

/// Solves the steady inclined flow of a config (`format` `"toml"` or `"json"`, with `KEY=VALUE`
/// overrides), from the automatic initial guess or `guess` (a dict with `Z`, `v_s`, `u_hat`
/// and, for kinetic models, `T_hat`). Returns (summary JSON, dict of profile arrays or None
/// when the solve did not converge).
#[pyfunction]
#[pyo3(signature = (text, format, source, sets, guess=None))]
fn incline<'py>(
    py: Python<'py>,
    text: &str,
    format: &str,
    source: &str,
    sets: Vec<String>,
    guess: Option<Bound<'py, PyDict>>,
) -> PyResult<(String, Option<Bound<'py, PyDict>>)> {
    let config: InclineConfig = read_schema(text, format, source, &sets)?;
    if config.solver.initial_guess.is_some() {
        return Err(value_error(
            "solver.initial_guess names a CSV file the command-line tool reads; from Python pass guess=dict(Z=…, v_s=…, u_hat=…, T_hat=…)",
        ));
    }
    let (problem, options) = config.problem().map_err(|e| value_error(format!("{source}: {e}")))?;
    let guess = match guess {
        None => None,
        Some(d) => {
            let col = |name: &str| -> PyResult<Vec<f64>> {
                match d.get_item(name)? {
                    Some(v) => v.extract::<Vec<f64>>(),
                    None => Ok(Vec::new()),
                }
            };
            Some(GuessProfile {
                z: col("Z")?,
                solid_fraction: col("v_s")?,
                velocity: col("u_hat")?,
                temperature: col("T_hat")?,
            })
        }
    };
    let start = std::time::Instant::now();
    let result = py
        .detach(|| granflow_incline::solve(&problem, &options, guess.as_ref()))
        .map_err(|e| value_error(format!("{source}: {e}")))?;
    let wall_seconds = start.elapsed().as_secs_f64();
    let profile = if result.report.converged() {
        Some(result.profile().map_err(|e| PyRuntimeError::new_err(e.to_string()))?)
    } else {
        None
    };
    let summary = InclineSummary::new(
        &config,
        &result,
        profile.as_ref(),
        options.tolerance,
        wall_seconds,
        source.into(),
    );
    let columns = match &profile {
        None => None,
        Some(p) => {
            let d = PyDict::new(py);
            let pts = &p.points;
            let put =
                |name: &str, f: &dyn Fn(&granflow_incline::ProfilePoint) -> Option<f64>| -> PyResult<()> {
                    let v: Vec<f64> = pts.iter().map(|q| f(q).unwrap_or(f64::NAN)).collect();
                    d.set_item(name, PyArray1::from_vec(py, v))
                };
            put("Z", &|q| Some(q.height_hat))?;
            put("v_s", &|q| Some(q.solid_fraction))?;
            put("u_hat", &|q| Some(q.velocity_hat))?;
            put("T_hat", &|q| q.temperature_hat)?;
            put("F1", &|q| q.coefficients.map(|c| c.collisional_fraction).filter(|x| x.is_finite()))?;
            put("beta1", &|q| q.coefficients.map(|c| c.beta1))?;
            put("beta2", &|q| q.coefficients.map(|c| c.beta2))?;
            put("beta3", &|q| q.coefficients.map(|c| c.beta3))?;
            put("z_m", &|q| Some(q.height))?;
            put("u_m_per_s", &|q| Some(q.velocity))?;
            put("T_m2_per_s2", &|q| q.temperature)?;
            put("shear_rate_per_s", &|q| Some(q.shear_rate))?;
            put("sigma_z_Pa", &|q| Some(q.sigma_z))?;
            put("tau_xz_Pa", &|q| Some(q.tau_xz))?;
            put("frictional_normal_stress_Pa", &|q| q.frictional_normal_stress)?;
            put("collisional_normal_stress_Pa", &|q| q.collisional_normal_stress)?;
            put("overburden_Pa", &|q| Some(q.overburden))?;
            put("energy_flux_W_per_m2", &|q| q.energy_flux)?;
            put("inertial_number", &|q| Some(q.inertial_number))?;
            let regime: Vec<&str> = pts.iter().map(|q| q.regime.as_str()).collect();
            d.set_item("regime", regime)?;
            Some(d)
        }
    };
    Ok((to_json(&summary)?, columns))
}

/// The plane-shear cell of thesis Sec. 3.2 on its own worker pool.
#[pyclass(module = "granflow._granflow")]
struct PlaneShear {
    cell: PlaneShearCell,
    pool: rayon::ThreadPool,
}

fn pool(threads: usize) -> PyResult<rayon::ThreadPool> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let limit = cores.max(2);
    if threads > limit {
        return Err(value_error(format!(
            "threads = {threads} is more than the {limit} this machine can use ({cores} cores); 0 uses all"
        )));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

fn dem_error(e: granflow_dem::DemError) -> PyErr {
    match e {
        granflow_dem::DemError::Checkpoint(_) | granflow_dem::DemError::Io(_) => {
            PyRuntimeError::new_err(e.to_string())
        }
        other => value_error(other),
    }
}

/// The inclined chute of thesis Sec. 3.4 on its own worker pool.
#[pyclass(module = "granflow._granflow")]
struct Chute {
    cell: granflow_cells::chute::ChuteCell,
    pool: rayon::ThreadPool,
}

/// The methods both DEM cells share (build from a config, checkpoints, stepping with the GIL
/// released, progress, summary), with each cell's own methods appended.
macro_rules! cell_class {
    ($class:ident, $cell:ty, $config:ty, $what:literal, { $($extra:tt)* }) => {
        #[pymethods]
        impl $class {
            #[doc = concat!("Builds ", $what, " from a config (`format` `\"toml\"` or `\"json\"`, `source` its name, `sets` `KEY=VALUE` overrides) on `threads` worker threads (0 = all cores; results do not depend on it), with the GIL released during the set-up.")]
            #[new]
            fn new(
                py: Python<'_>,
                text: &str,
                format: &str,
                source: &str,
                sets: Vec<String>,
                threads: usize,
            ) -> PyResult<Self> {
                let config: $config = read_schema(text, format, source, &sets)?;
                config.validate().map_err(|e| value_error(format!("{source}: {e}")))?;
                let pool = pool(threads)?;
                let cell = py.detach(|| pool.install(|| <$cell>::new(config))).map_err(dem_error)?;
                Ok($class { cell, pool })
            }

            /// Restores a cell from a checkpoint file written by `save_checkpoint` or by the
            /// command-line tool (its caller data is ignored).
            #[staticmethod]
            fn from_checkpoint(path: PathBuf, threads: usize) -> PyResult<Self> {
                let bytes = std::fs::read(&path)
                    .map_err(|e| PyRuntimeError::new_err(format!("reading {}: {e}", path.display())))?;
                let (cell, _) = <$cell>::from_checkpoint(&bytes)
                    .map_err(|e| PyRuntimeError::new_err(format!("{}: {e}", path.display())))?;
                Ok($class { cell, pool: pool(threads)? })
            }

            /// Writes a checkpoint (atomically: a temporary file renamed into place).
            fn save_checkpoint(&self, path: PathBuf) -> PyResult<()> {
                let bytes = self.cell.to_checkpoint(&[]).map_err(dem_error)?;
                let tmp = path.with_extension("tmp-python");
                std::fs::write(&tmp, &bytes)
                    .and_then(|()| std::fs::rename(&tmp, &path))
                    .map_err(|e| PyRuntimeError::new_err(format!("writing {}: {e}", path.display())))
            }

            /// Advances at most `max_steps` steps with the GIL released (fewer at the end).
            fn advance(&mut self, py: Python<'_>, max_steps: u64) -> PyResult<()> {
                let (cell, pool) = (&mut self.cell, &self.pool);
                py.detach(|| pool.install(|| cell.advance(max_steps))).map_err(dem_error)
            }

            /// Whether the run has ended.
            #[getter]
            fn finished(&self) -> bool {
                self.cell.is_finished()
            }

            /// (phase name, step, estimated total steps, time since shearing or flowing began,
            /// in s, or −1 before).
            fn progress(&self) -> (&'static str, u64, u64, f64) {
                let p = self.cell.progress();
                (p.phase.name(), p.step, p.estimated_total_steps, p.shear_time)
            }

            /// The summary as JSON text (the library's summary struct); a ValueError before
            /// the run has ended.
            fn summary_json(&self) -> PyResult<String> {
                if !self.cell.is_finished() {
                    return Err(value_error("the run has not finished: call advance until finished"));
                }
                to_json(&self.cell.summary().map_err(dem_error)?)
            }

            $($extra)*
        }
    };
}

cell_class!(PlaneShear, PlaneShearCell, PlaneShearConfig, "the plane-shear cell", {
    /// The time series (the columns of `timeseries.csv`): float arrays and `phase` (list of str).
    fn timeseries<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let recs = self.cell.records();
        let d = PyDict::new(py);
        let col = |f: &dyn Fn(&granflow_cells::plane_shear::Record) -> f64| -> Vec<f64> {
            recs.iter().map(f).collect()
        };
        d.set_item("time", PyArray1::from_vec(py, col(&|r| r.time)))?;
        d.set_item("shear_time", PyArray1::from_vec(py, col(&|r| r.shear_time)))?;
        let phases: Vec<&str> = recs.iter().map(|r| r.phase.name()).collect();
        d.set_item("phase", phases)?;
        d.set_item("bottom_velocity", PyArray1::from_vec(py, col(&|r| r.bottom_velocity)))?;
        let values: Vec<Vec<f64>> = recs.iter().map(|r| r.obs.values()).collect();
        for (k, name) in Observables::NAMES.iter().enumerate() {
            d.set_item(*name, PyArray1::from_vec(py, values.iter().map(|v| v[k]).collect()))?;
        }
        Ok(d)
    }

    /// The layer profiles of the steady state (the columns of `profiles.csv`, z in m).
    fn profiles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = self.cell.profiles();
        let d = PyDict::new(py);
        let col = |f: &dyn Fn(&granflow_cells::measure::LayerProfile) -> f64| -> Vec<f64> {
            p.iter().map(f).collect()
        };
        d.set_item("z", PyArray1::from_vec(py, col(&|q| q.z)))?;
        d.set_item("solid_fraction", PyArray1::from_vec(py, col(&|q| q.solid_fraction)))?;
        d.set_item("mean_velocity_x", PyArray1::from_vec(py, col(&|q| q.mean_velocity_x)))?;
        d.set_item("fluctuation_x", PyArray1::from_vec(py, col(&|q| q.fluctuation_x)))?;
        d.set_item("fluctuation_y", PyArray1::from_vec(py, col(&|q| q.fluctuation_y)))?;
        d.set_item("fluctuation_z", PyArray1::from_vec(py, col(&|q| q.fluctuation_z)))?;
        d.set_item("velocity_correlation_xz", PyArray1::from_vec(py, col(&|q| q.velocity_correlation_xz)))?;
        let central = self.cell.central_layers();
        let flags: Vec<bool> = (0..p.len()).map(|l| central.contains(&l)).collect();
        d.set_item("central", PyArray1::from_vec(py, flags))?;
        Ok(d)
    }
});

cell_class!(
    Chute,
    granflow_cells::chute::ChuteCell,
    granflow_cells::chute::ChuteConfig,
    "the inclined chute",
    {
        /// The summary as the flat JSON of `summary.json` (`x` and `x_err`, no layers); a
        /// ValueError before the run has ended.
        fn flat_summary_json(&self) -> PyResult<String> {
            if !self.cell.is_finished() {
                return Err(value_error("the run has not finished: call advance until finished"));
            }
            let s = self.cell.summary().map_err(dem_error)?;
            to_json(&s.flat_json().map_err(dem_error)?)
        }

        /// The steady profile: float arrays named as the columns of `profile.csv`.
        fn profile<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
            let rows = self.cell.summary().map_err(dem_error)?.profile_rows();
            let d = PyDict::new(py);
            for (k, name) in granflow_cells::chute::PROFILE_COLUMNS.iter().enumerate() {
                d.set_item(*name, PyArray1::from_vec(py, rows.iter().map(|r| r[k]).collect()))?;
            }
            Ok(d)
        }

        /// The records: float arrays `time`, `flow_time`, `mean_velocity`, `kinetic_energy`,
        /// `coordination_number` and `phase` (list of str).
        fn timeseries<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
            let recs = self.cell.records();
            let d = PyDict::new(py);
            type Column = (&'static str, fn(&granflow_cells::chute::ChuteRecord) -> f64);
            let fields: [Column; 5] = [
                ("time", |r| r.time),
                ("flow_time", |r| r.flow_time),
                ("mean_velocity", |r| r.mean_velocity),
                ("kinetic_energy", |r| r.kinetic_energy),
                ("coordination_number", |r| r.coordination_number),
            ];
            for (name, f) in fields {
                d.set_item(name, PyArray1::from_vec(py, recs.iter().map(f).collect()))?;
            }
            let phases: Vec<&str> = recs.iter().map(|r| r.phase.name()).collect();
            d.set_item("phase", phases)?;
            Ok(d)
        }
    }
);

/// A structured value as JSON, without the panic of `json!` on a value that cannot be one.
fn json_value(value: &impl serde::Serialize) -> PyResult<serde_json::Value> {
    serde_json::to_value(value).map_err(|e| PyRuntimeError::new_err(format!("serialising a result: {e}")))
}

/// Reads the text of a points table; errors name `source` (the file, or `points table`).
fn read_points(text: &str, source: &str) -> PyResult<Vec<granflow_fit::DemPoint>> {
    granflow_fit::parse_points_csv(text).map_err(|e| value_error(format!("{source}: {e}")))
}

/// Checks that an option is a finite number, naming it.
fn check_finite(name: &str, value: f64) -> PyResult<()> {
    if value.is_finite() { Ok(()) } else { Err(value_error(format!("{name} = {value} is not finite"))) }
}

/// The defaults of `fit_framework`'s options (those of `granflow fit framework`), for the
/// Python signature.
fn framework_defaults() -> Vec<(&'static str, f64)> {
    use granflow_fit::framework::{
        DEFAULT_GROUP_TOLERANCE, DEFAULT_KINETIC_TOLERANCE, DEFAULT_QUASI_STATIC_INERTIAL_NUMBER,
        THESIS_KINETIC,
    };
    vec![
        ("quasi_static_inertial_number", DEFAULT_QUASI_STATIC_INERTIAL_NUMBER),
        ("kinetic_tolerance", DEFAULT_KINETIC_TOLERANCE),
        ("group_tolerance", DEFAULT_GROUP_TOLERANCE),
        ("max_solid_fraction", THESIS_KINETIC.max_solid_fraction),
        ("restitution", THESIS_KINETIC.restitution),
    ]
}

/// Fits the extended critical-state framework of thesis Ch. 5 to the points table `text`
/// (`source`: its file, or None for text), with the options of `granflow fit framework`, with
/// the GIL released. Returns the JSON of `framework.json` (`files` empty and `model` null: this
/// writes nothing and draws no model) plus `points`, every point's classification (the rows of
/// the command's `points.csv`). With `strict`, a part that could not be fitted is a ValueError.
#[pyfunction]
#[pyo3(signature = (
    text,
    source,
    quasi_static_inertial_number,
    kinetic_tolerance,
    group_tolerance,
    max_solid_fraction,
    restitution,
    strict
))]
#[allow(clippy::too_many_arguments)]
fn fit_framework(
    py: Python<'_>,
    text: &str,
    source: Option<String>,
    quasi_static_inertial_number: f64,
    kinetic_tolerance: f64,
    group_tolerance: f64,
    max_solid_fraction: f64,
    restitution: f64,
    strict: bool,
) -> PyResult<String> {
    use granflow_fit::framework::FrameworkOptions;
    use serde_json::json;
    let shown = source.clone().unwrap_or_else(|| "points table".into());
    let points = read_points(text, &shown)?;
    let options = FrameworkOptions {
        quasi_static_inertial_number,
        kinetic: granflow_rheology::KineticParams { max_solid_fraction, restitution },
        kinetic_tolerance,
        group_tolerance,
    };
    // The options first, by the names of the Python call (`kinetic` is the library's table).
    options.validate().map_err(|e| match e {
        granflow_fit::FitError::OutOfRange { field, value, expected } => value_error(format!(
            "{} = {value} is out of range: {expected}",
            field.trim_start_matches("kinetic.")
        )),
        other => value_error(other),
    })?;
    let fit = py
        .detach(|| granflow_fit::framework::fit_framework(&points, &options))
        .map_err(|e| value_error(format!("{shown}: {e}")))?;
    let missing = fit.not_fitted();
    if strict && !missing.is_empty() {
        let list: Vec<String> = missing.iter().map(|(w, r)| format!("{w}: {r}")).collect();
        return Err(value_error(format!(
            "strict: {} part(s) of the framework could not be fitted to {shown}: {}",
            missing.len(),
            list.join("; ")
        )));
    }
    let mut v = json_value(&fit.report())?;
    if let Some(m) = v.as_object_mut() {
        m.insert("points_file".into(), json!(source));
        m.insert("model".into(), serde_json::Value::Null);
        m.insert("files".into(), json!(Vec::<String>::new()));
        m.insert("points".into(), json_value(&fit.points)?);
    }
    to_json(&v)
}

/// A named preset; the error names the argument.
fn named_preset(name: &str, argument: &str) -> PyResult<granflow_rheology::ParameterSet> {
    granflow_rheology::presets::preset(name).ok_or_else(|| {
        value_error(format!(
            "{argument}: unknown preset `{name}`; valid presets: {}",
            granflow_rheology::presets::PRESET_NAMES.join(", ")
        ))
    })
}

/// The keys of `fit.json` (`granflow fit model`), plus the `params.toml` text.
#[derive(serde::Serialize)]
struct FitModelSummary<'a> {
    command: &'static str,
    points_file: Option<String>,
    model: &'static str,
    preset: &'a str,
    params: Option<String>,
    skipped_unsteady_points: Vec<String>,
    relative_error_floor: f64,
    #[serde(flatten)]
    calibration: &'a granflow_fit::calibrate::Calibration,
    files: Vec<String>,
    params_toml: String,
}

/// Fits `model`'s parameters to the points table `text` (`source`: its file, or None) by
/// weighted nonlinear least squares, as `granflow fit model`, with the GIL released.
///
/// `preset` gives the start values and the reference (default: the model's thesis set);
/// `params_json` (a JSON object with the keys of a `--params` file; `params_source` names it)
/// overrides the start values; `fixed` are (key, value or None for the start value), `freed` keys
/// freed beyond the defaults, `bounds` (key, lower, upper); `reference` a preset name or
/// `"none"` (default: the preset). Returns the JSON of `fit.json` (`files` empty) with
/// `params_toml`, the text of `params.toml`.
#[pyfunction]
#[pyo3(signature = (
    text,
    source,
    model,
    preset,
    params_json,
    params_source,
    fixed,
    freed,
    bounds,
    reference,
    random_starts,
    seed,
    error_floor,
    include_unsteady,
    formulation = "stresses"
))]
#[allow(clippy::too_many_arguments)]
fn fit_model(
    py: Python<'_>,
    text: &str,
    source: Option<String>,
    model: &str,
    preset: Option<String>,
    params_json: Option<&str>,
    params_source: Option<String>,
    fixed: Vec<(String, Option<f64>)>,
    freed: Vec<String>,
    bounds: Vec<(String, f64, f64)>,
    reference: Option<String>,
    random_starts: usize,
    seed: u64,
    error_floor: f64,
    include_unsteady: bool,
    formulation: &str,
) -> PyResult<String> {
    use granflow_fit::calibrate::{FitOptions, ParameterChoice, calibrate};
    let kind: ModelKind = model.parse().map_err(|e| value_error(format!("model: {e}")))?;
    let preset_name = preset.unwrap_or_else(|| granflow_fit::calibrate::default_preset(kind).to_string());
    let mut start = named_preset(&preset_name, "preset")?;
    if let Some(json) = params_json {
        let shown = params_source.clone().unwrap_or_else(|| "params".into());
        let patch: ParameterPatch = read_schema(json, "json", &shown, &[])?;
        patch.apply(&mut start, &preset_name).map_err(|e| value_error(format!("{shown}: {e}")))?;
    }
    let reference_name = reference.unwrap_or_else(|| preset_name.clone());
    let reference = match reference_name.as_str() {
        "none" => None,
        name => Some((name.to_string(), named_preset(name, "reference")?)),
    };
    if let Some((name, set)) = &reference {
        set.build(kind)
            .map_err(|e| value_error(format!("reference: preset {name} does not build model {kind}: {e}")))?;
    }
    check_finite("error_floor", error_floor)?;
    if error_floor < 0.0 {
        return Err(value_error(format!("error_floor = {error_floor} is out of range: ≥ 0")));
    }
    for (key, value) in &fixed {
        if let Some(v) = value {
            check_finite(&format!("fix[{key}]"), *v)?;
        }
    }
    for (key, lo, hi) in &bounds {
        check_finite(&format!("bounds[{key}] lower"), *lo)?;
        check_finite(&format!("bounds[{key}] upper"), *hi)?;
    }
    let options = FitOptions {
        fixed,
        freed,
        bounds,
        random_starts,
        seed,
        relative_error_floor: error_floor,
        formulation: match formulation {
            "stresses" => granflow_fit::calibrate::Formulation::Stresses,
            "void-ratio-friction" => granflow_fit::calibrate::Formulation::VoidRatioFriction,
            other => {
                return Err(value_error(format!(
                    "formulation = {other:?}: expected \"stresses\" or \"void-ratio-friction\""
                )));
            }
        },
        ..FitOptions::default()
    };
    let choice = ParameterChoice::new(kind, &start, &options).map_err(|e| {
        value_error(format!("choosing the parameters of {kind} (start: preset {preset_name}): {e}"))
    })?;
    let shown = source.clone().unwrap_or_else(|| "points table".into());
    let all = read_points(text, &shown)?;
    let (points, unsteady): (Vec<_>, Vec<_>) =
        all.into_iter().partition(|p| p.steady_state_found || include_unsteady);
    let fit = py
        .detach(|| calibrate(&points, &choice, reference.as_ref().map(|(n, s)| (n.as_str(), s)), &options))
        .map_err(|e| match e {
            granflow_fit::FitError::NoFit { .. } => {
                PyRuntimeError::new_err(format!("fitting {kind} to {shown}: {e}"))
            }
            other => value_error(format!("fitting {kind} to {shown}: {other}")),
        })?;
    let patch = granflow_fit::calibrate::params_patch(
        kind,
        &fit.parameter_set,
        format!("granflow.fit_model(model={kind}) of {shown} (start: preset {preset_name})"),
    );
    let mut params_toml = format!(
        "# {kind} parameters fitted by `granflow.fit_model` to {shown}.\n# Use: granflow state --model \
         {kind} --preset {preset_name} --params params.toml …, or granflow.Model(\"{kind}\", \
         \"{preset_name}\", params=<this text>)\n"
    );
    params_toml.push_str(
        &toml::to_string(&patch)
            .map_err(|e| PyRuntimeError::new_err(format!("serialising the params TOML: {e}")))?,
    );
    to_json(&FitModelSummary {
        command: "fit model",
        points_file: source,
        model: kind.name(),
        preset: &preset_name,
        params: params_json.map(|_| params_source.unwrap_or_else(|| "params".into())),
        skipped_unsteady_points: unsteady.iter().map(|p| p.name.clone()).collect(),
        relative_error_floor: error_floor,
        calibration: &fit,
        files: Vec::new(),
        params_toml,
    })
}

/// The defaults of `fit_model`'s numeric options (those of `granflow fit model`), for the
/// Python signature: `random_starts`, `seed`, `error_floor`.
fn fit_model_defaults() -> (usize, u64, f64) {
    let o = granflow_fit::calibrate::FitOptions::default();
    (o.random_starts, o.seed, o.relative_error_floor)
}

/// A TOML text (a `--params` file, a config) as the JSON of its table, so that Python can merge
/// keyword overrides into it; errors name `source` and the line.
#[pyfunction]
fn toml_to_json(text: &str, source: &str) -> PyResult<String> {
    to_json(&granflow_config::parse_toml(text, source).map_err(value_error)?)
}

/// Expands a campaign (`format` `"toml"`: a file's text, or `"json"`: a dict; `source` names it)
/// to its points, as `granflow campaign` does before it runs anything: the base config is the
/// file `campaign.base_config` (relative to `base_dir`) with `[base]` merged in; each point's
/// config adds its series's base and its axis values, and is checked against the cell's schema.
/// Returns a JSON list, one object a point: `name`, `index`, `series` (or null), `chain`,
/// `starts_from` (index or null), `settings` (a list of [key, value] in axis order), `cell` and
/// `config` (the full config table).
#[pyfunction]
fn campaign_points(text: &str, format: &str, source: &str, base_dir: PathBuf) -> PyResult<String> {
    use granflow_campaign::{CampaignConfig, CellKind, merge_tables};
    use serde_json::json;
    let cfg: CampaignConfig = read_schema(text, format, source, &[])?;
    let mut base = match &cfg.campaign.base_config {
        Some(rel) => {
            let p = base_dir.join(rel);
            let t = std::fs::read_to_string(&p).map_err(|e| {
                value_error(format!("{source}: campaign.base_config: reading {}: {e}", p.display()))
            })?;
            granflow_config::parse_toml(&t, &p.display().to_string())
                .map_err(|e| value_error(format!("{source}: campaign.base_config: {e}")))?
        }
        None => toml::Table::new(),
    };
    merge_tables(&mut base, &cfg.base);
    let points = cfg.points().map_err(|e| value_error(format!("{source}: {e}")))?;
    let mut out = Vec::with_capacity(points.len());
    for p in &points {
        let table = p.config_table(&base).map_err(|e| value_error(format!("{source}: {e}")))?;
        let shown = format!("{source}: point {}", p.name);
        match cfg.campaign.cell {
            CellKind::PlaneShear => {
                let c: PlaneShearConfig =
                    granflow_config::from_table(table.clone(), &shown).map_err(value_error)?;
                c.validate().map_err(|e| value_error(format!("{shown}: {e}")))?;
            }
            CellKind::Chute => {
                let c: granflow_cells::chute::ChuteConfig =
                    granflow_config::from_table(table.clone(), &shown).map_err(value_error)?;
                c.validate().map_err(|e| value_error(format!("{shown}: {e}")))?;
            }
            CellKind::RingShear => {
                let c: granflow_cells::ring_shear::RingShearConfig =
                    granflow_config::from_table(table.clone(), &shown).map_err(value_error)?;
                c.validate().map_err(|e| value_error(format!("{shown}: {e}")))?;
            }
        }
        out.push(json!({
            "name": p.name,
            "index": p.index,
            "series": p.series,
            "chain": p.chain,
            "starts_from": p.starts_from,
            "settings": json_value(&p.settings)?,
            "cell": cfg.campaign.cell.name(),
            "config": json_value(&table)?,
        }));
    }
    to_json(&out)
}

/// The names of the parameter presets.
#[pyfunction]
fn presets() -> Vec<&'static str> {
    granflow_rheology::presets::PRESET_NAMES.to_vec()
}

/// The version shared by the crates, the CLI and this package.
#[pyfunction]
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

/// The native module.
#[pymodule]
fn _granflow(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()?;
    m.add_class::<PlaneShear>()?;
    m.add_class::<Chute>()?;
    m.add_function(wrap_pyfunction!(incline, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(fit_framework, m)?)?;
    m.add_function(wrap_pyfunction!(fit_model, m)?)?;
    m.add_function(wrap_pyfunction!(toml_to_json, m)?)?;
    m.add_function(wrap_pyfunction!(campaign_points, m)?)?;
    let defaults = PyDict::new(m.py());
    for (name, value) in framework_defaults() {
        defaults.set_item(name, value)?;
    }
    m.add("FRAMEWORK_DEFAULTS", defaults)?;
    let (random_starts, seed, error_floor) = fit_model_defaults();
    let defaults = PyDict::new(m.py());
    defaults.set_item("random_starts", random_starts)?;
    defaults.set_item("seed", seed)?;
    defaults.set_item("error_floor", error_floor)?;
    m.add("FIT_MODEL_DEFAULTS", defaults)?;
    m.add("STATE_ARRAYS", STATE_ARRAYS.to_vec())?;
    Ok(())
}
