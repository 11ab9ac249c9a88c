//! `granflow state`: one constitutive-model state at (e, γ̇d), or the inverse of a shear test
//! when `--sigma-z` replaces one of them (stress-controlled: σz and γ̇d give e; σz and e give γ̇d).

use anyhow::{Context, bail};
use granflow_rheology::ModelKind;

use crate::rheology_args::{ModelArgs, StateRecord, parse_model, positive};

/// Flags of `granflow state`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model: savage1982, savage1998, louge2003, stress-coefficient, mu-i.
    #[arg(long, value_parser = parse_model, value_name = "MODEL")]
    pub model: ModelKind,
    #[command(flatten)]
    pub params: ModelArgs,
    /// Void ratio e (dimensionless, above the model's minimum e_m = (1 − v_s^m)/v_s^m).
    #[arg(long, value_name = "E")]
    pub void_ratio: Option<f64>,
    /// Characteristic shear velocity γ̇d in m/s (> 0).
    #[arg(long, value_name = "M_PER_S")]
    pub shear_velocity: Option<f64>,
    /// Vertical normal stress σz in Pa: with --shear-velocity, solves for the void ratio of a
    /// stress-controlled test; with --void-ratio, for the shear velocity.
    #[arg(long, value_name = "PA")]
    pub sigma_z: Option<f64>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `granflow state`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let text = evaluate(&args)?;
    println!("{text}");
    Ok(())
}

/// The text `granflow state` prints (table or JSON), or the error it reports.
pub fn evaluate(args: &Args) -> anyhow::Result<String> {
    let p = &args.params;
    p.check_material()?;
    let set = p.parameter_set()?;
    let model = p.build(&set, args.model)?;
    let (rho, d) = (p.density, p.diameter);
    let mut solved = None;
    let state = match (args.void_ratio, args.shear_velocity, args.sigma_z) {
        (Some(e), Some(gd), None) => {
            model.state(e, gd, rho).with_context(|| format!("{} at e = {e}, γ̇d = {gd} m/s", args.model))?
        }
        (None, Some(gd), Some(s)) => {
            positive("--sigma-z", s, "Pa")?;
            let sol = model.void_ratio_at_stress(s, gd, rho).context("solving for the void ratio")?;
            solved = Some(("void ratio", sol.other_void_ratios.clone(), sol.void_ratio, gd));
            sol.state
        }
        (Some(e), None, Some(s)) => {
            positive("--sigma-z", s, "Pa")?;
            let sol = model.shear_velocity_at_stress(e, s, rho).context("solving for the shear velocity")?;
            solved = Some(("shear velocity", sol.other_shear_velocities.clone(), e, sol.shear_velocity));
            sol.state
        }
        _ => bail!(
            "give exactly two of --void-ratio, --shear-velocity and --sigma-z (the state is (e, γ̇d); \
             --sigma-z with one of them solves for the other)"
        ),
    };
    let (e, gd) = match solved {
        Some((_, _, e, gd)) => (e, gd),
        None => (args.void_ratio.unwrap_or_default(), args.shear_velocity.unwrap_or_default()),
    };
    let mut rec = StateRecord::empty(args.model, e, gd, d);
    rec.fill(&model, &state, rho);
    if let Some((what, others, ..)) = &solved
        && !others.is_empty()
    {
        rec.notes
            .push(format!("other {what}s with the same sigma_z (dilute or unstable branch): {others:?}"));
    }
    if args.json {
        let mut v = serde_json::to_value(&rec).context("serialising the state")?;
        if let Some(obj) = v.as_object_mut() {
            obj.insert("preset".into(), p.preset.clone().into());
            obj.insert("source".into(), set.source.clone().into());
            obj.insert("density".into(), rho.into());
            obj.insert("diameter".into(), d.into());
        }
        return serde_json::to_string(&v).context("serialising the state");
    }
    Ok(table(&rec, &p.preset, &set.source, rho, d))
}

/// The human-readable table.
fn table(r: &StateRecord, preset: &str, source: &str, rho: f64, d: f64) -> String {
    let mut out = String::new();
    let mut line = |name: &str, value: Option<f64>, unit: &str| {
        if let Some(v) = value {
            out.push_str(&format!("{name:<22} {v:<14.6e} {unit}\n"));
        }
    };
    line("void ratio e", Some(r.e), "");
    line("shear velocity γ̇d", Some(r.gd), "m/s");
    line("shear rate γ̇", Some(r.shear_rate), &format!("1/s (d = {d} m)"));
    line("sigma_z", r.sigma_z, "Pa");
    line("  frictional", r.sigma_z_frictional, "Pa");
    line("  kinetic/collisional", r.sigma_z_collisional, "Pa");
    line("tau_xz", r.tau_xz, "Pa");
    line("  frictional", r.tau_xz_frictional, "Pa");
    line("  kinetic/collisional", r.tau_xz_collisional, "Pa");
    line("mu = tau_xz/sigma_z", r.mu, "");
    line("T", r.temperature, "m²/s²");
    line("I", r.inertial_number, &format!("(ρ = {rho} kg/m³)"));
    line("Sa⁻¹", r.inverse_savage_number, "");
    line("F1", r.f1, "");
    line("e_cs", r.e_cs, "");
    line("beta1", r.beta1, "");
    line("beta2", r.beta2, "");
    line("beta3", r.beta3, "");
    let mut head = format!("model {} — preset {preset} ({source})\n", r.model);
    if let Some(regime) = r.regime {
        let share =
            r.collisional_share.map(|s| format!(" (collisional share of σz {s:.4})")).unwrap_or_default();
        out.push_str(&format!("{:<22} {regime}{share}\n", "regime"));
    }
    for n in &r.notes {
        out.push_str(&format!("note: {n}\n"));
    }
    head.push_str(out.trim_end());
    head
}
