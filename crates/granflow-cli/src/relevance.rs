//! `granflow relevance`: how deep must an avalanche of particles of diameter d flowing at mean
//! velocity ū be to sit in a given state of a model (thesis Ch. 4, Eq. 4.1–4.2, Fig. 4.2)?

use std::path::PathBuf;

use anyhow::Context;
use granflow_plot::{Figure, Marker, Panel, Scale, Series};
use granflow_rheology::ModelKind;
use granflow_rheology::relevance::{Avalanche, AvalancheState};

use crate::output::{CsvTable, Reuse, cell, prepare_out_dir, write_json};
use crate::rheology_args::{ModelArgs, parse_model, positive};

/// Flags of `granflow relevance`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model: savage1982, savage1998, louge2003, stress-coefficient, mu-i.
    #[arg(long, value_parser = parse_model, value_name = "MODEL", default_value = "savage1982")]
    pub model: ModelKind,
    /// Named parameter set (see `granflow state --help`).
    #[arg(long, value_name = "NAME", default_value = "table-6.1")]
    pub preset: String,
    /// TOML file whose keys override the preset (unknown keys are errors).
    #[arg(long, value_name = "FILE.toml")]
    pub params: Option<PathBuf>,
    /// Override one parameter: KEY=VALUE with KEY as in a --params file (e.g. `--set beta1.m2=300`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Void ratio e of the flowing mass (the thesis assesses 0.995).
    #[arg(long, default_value_t = 0.995, value_name = "E", allow_negative_numbers = true)]
    pub void_ratio: f64,
    /// Mean particle diameters d in m, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        required = true,
        value_name = "M[,M2…]",
        allow_negative_numbers = true
    )]
    pub diameter: Vec<f64>,
    /// Mean flow velocities ū in m/s, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        required = true,
        value_name = "M_PER_S[,…]",
        allow_negative_numbers = true
    )]
    pub velocity: Vec<f64>,
    /// Particle density ρ in kg/m³ (polystyrene beads of the thesis: 1095; rock ≈ 2650).
    #[arg(long, default_value_t = 1095.0, value_name = "KG_PER_M3", allow_negative_numbers = true)]
    pub density: f64,
    /// Acceleration of gravity g in m/s².
    #[arg(long, default_value_t = 9.81, value_name = "M_PER_S2", allow_negative_numbers = true)]
    pub gravity: f64,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write relevance.csv, relevance.json and relevance.png/.svg (log H – log ūd, log σz –
    /// log γ̇d, like thesis Fig. 4.2) into this folder.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace the earlier run of this command in the output folder (its files only).
    #[arg(long)]
    pub force: bool,
}

/// One evaluated avalanche.
#[derive(Debug, serde::Serialize)]
struct Row {
    diameter: f64,
    mean_velocity: f64,
    #[serde(flatten)]
    state: AvalancheState,
}

/// Runs `granflow relevance`.
pub fn run(args: Args) -> anyhow::Result<()> {
    positive("--density", args.density, "kg/m³")?;
    positive("--gravity", args.gravity, "m/s²")?;
    for &d in &args.diameter {
        positive("--diameter", d, "m")?;
    }
    for &u in &args.velocity {
        positive("--velocity", u, "m/s")?;
    }
    let margs = ModelArgs {
        preset: args.preset.clone(),
        params: args.params.clone(),
        set: args.set.clone(),
        density: args.density,
        diameter: args.diameter[0],
    };
    let set = margs.parameter_set()?;
    let model = margs.build(&set, args.model)?;
    let mut rows = Vec::new();
    for &d in &args.diameter {
        for &u in &args.velocity {
            let a = Avalanche {
                void_ratio: args.void_ratio,
                diameter: d,
                density: args.density,
                mean_velocity: u,
                gravity: args.gravity,
            };
            let state =
                a.state(&model).with_context(|| format!("{} at d = {d} m, ū = {u} m/s", args.model))?;
            rows.push(Row { diameter: d, mean_velocity: u, state });
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!(
            "{} ({}), e = {}, ρ = {} kg/m³: depth H at which the flow is in that state (Eq. 4.1–4.2)",
            args.model, args.preset, args.void_ratio, args.density
        );
        println!(
            "{:>10} {:>10} {:>12} {:>12} {:>12} {:>12} {:>8} {:>10}  regime",
            "d (m)", "ū (m/s)", "H (m)", "γ̇ (1/s)", "γ̇d (m/s)", "σz (Pa)", "μ", "I"
        );
        for r in &rows {
            let s = &r.state;
            println!(
                "{:>10.4} {:>10.3} {:>12.4} {:>12.4} {:>12.4} {:>12.4e} {:>8.4} {:>10.4}  {}",
                r.diameter,
                r.mean_velocity,
                s.flow_depth,
                s.shear_rate,
                s.shear_velocity,
                s.sigma_z,
                s.friction_coefficient,
                s.inertial_number,
                s.regime
            );
        }
    }
    if let Some(dir) = &args.out {
        write_outputs(dir, &args, &rows)?;
    }
    Ok(())
}

fn write_outputs(dir: &std::path::Path, args: &Args, rows: &[Row]) -> anyhow::Result<()> {
    prepare_out_dir(dir, "relevance", &["relevance*"], Reuse::from_flags(false, args.force)?)?;
    let mut t = CsvTable::new([
        "d",
        "u_mean",
        "H",
        "shear_rate",
        "gd",
        "sigma_z",
        "tau_xz",
        "mu",
        "I",
        "inverse_savage",
        "v_s",
        "regime",
    ])?;
    for r in rows {
        let s = &r.state;
        let mut cells: Vec<String> = [
            r.diameter,
            r.mean_velocity,
            s.flow_depth,
            s.shear_rate,
            s.shear_velocity,
            s.sigma_z,
            s.tau_xz,
            s.friction_coefficient,
            s.inertial_number,
            s.inverse_savage,
            s.solid_fraction,
        ]
        .iter()
        .map(|&x| cell(Some(x)))
        .collect();
        cells.push(s.regime.to_string());
        t.row(cells)?;
    }
    t.save(&dir.join("relevance.csv"))?;
    write_json(&dir.join("relevance.json"), rows)?;
    let mut depth = Panel::new(
        format!("(b) flow depth at e = {} ({})", args.void_ratio, args.model),
        "ū·d (m²/s)",
        "flow depth H (m)",
    )
    .with_scales(Scale::Log10, Scale::Log10);
    let mut stress =
        Panel::new("(a) σz against γ̇d", "γ̇d (m/s)", "σz (Pa)").with_scales(Scale::Log10, Scale::Log10);
    for (k, &d) in args.diameter.iter().enumerate() {
        let mine: Vec<&Row> = rows.iter().filter(|r| r.diameter == d).collect();
        let label = format!("d = {d} m");
        depth.push(
            Series::line(&label, mine.iter().map(|r| (r.mean_velocity * d, r.state.flow_depth)).collect())
                .with_marker(Marker::LinePoints)
                .with_color(k),
        );
        stress.push(
            Series::line(&label, mine.iter().map(|r| (r.state.shear_velocity, r.state.sigma_z)).collect())
                .with_marker(Marker::LinePoints)
                .with_color(k),
        );
    }
    Figure::new(vec![stress, depth], 2).save(&dir.join("relevance.png"), &dir.join("relevance.svg"))?;
    eprintln!("wrote {}", dir.display());
    Ok(())
}
