//! `granflow state`: one constitutive-model state at (e, γ̇d), or the inverse of a shear test
//! when `--sigma-z` replaces one of them (stress-controlled: σz and γ̇d give e; σz and e give γ̇d).

use anyhow::{Context, bail};
use granflow_rheology::ModelKind;

use granflow_rheology::record::StateJson;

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
    #[arg(long, value_name = "E", allow_negative_numbers = true)]
    pub void_ratio: Option<f64>,
    /// Characteristic shear velocity γ̇d in m/s (> 0).
    #[arg(long, value_name = "M_PER_S", allow_negative_numbers = true)]
    pub shear_velocity: Option<f64>,
    /// Vertical normal stress σz in Pa: with --shear-velocity, solves for the void ratio of a
    /// stress-controlled test; with --void-ratio, for the shear velocity.
    #[arg(long, value_name = "PA", allow_negative_numbers = true)]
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
            solved = Some(("void ratios", sol.other_void_ratios.clone(), sol.void_ratio, gd));
            sol.state
        }
        (Some(e), None, Some(s)) => {
            positive("--sigma-z", s, "Pa")?;
            let sol = model.shear_velocity_at_stress(e, s, rho).context("solving for the shear velocity")?;
            solved =
                Some(("shear velocities (m/s)", sol.other_shear_velocities.clone(), e, sol.shear_velocity));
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
        rec.notes.push(format!(
            "other {what} with the same sigma_z (another branch; see docs/models.md, inverses): {others:?}"
        ));
    }
    if args.json {
        let json =
            StateJson { record: &rec, preset: &p.preset, source: &set.source, density: rho, diameter: d };
        return serde_json::to_string(&json).context("serialising the state");
    }
    Ok(table(&rec, &p.preset, &set.source, rho, d))
}

/// A number with 7 significant digits, in plain notation between 10⁻³ and 10⁶.
fn sig(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-3..1e6).contains(&a) {
        let digits = (6 - a.log10().floor() as i32).clamp(0, 12) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
    } else {
        format!("{v:.6e}")
    }
}

/// Pads `s` to `width` visible characters (combining marks such as the dot of γ̇ take no column).
fn pad(s: &str, width: usize) -> String {
    let visible = s.chars().filter(|c| !('\u{0300}'..='\u{036f}').contains(c)).count();
    format!("{s}{}", " ".repeat(width.saturating_sub(visible)))
}

/// The human-readable table.
fn table(r: &StateRecord, preset: &str, source: &str, rho: f64, d: f64) -> String {
    let mut out = String::new();
    let mut line = |name: &str, value: Option<f64>, unit: &str| {
        if let Some(v) = value {
            out.push_str(format!("{} {} {unit}", pad(name, 22), pad(&sig(v), 14)).trim_end());
            out.push('\n');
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
        out.push_str(&format!("{} {regime}{share}\n", pad("regime", 22)));
    }
    for n in &r.notes {
        out.push_str(&format!("note: {n}\n"));
    }
    head.push_str(out.trim_end());
    head
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_and_padding_read_well() {
        assert_eq!(sig(0.75), "0.75");
        assert_eq!(sig(31125.846270808986), "31125.85");
        assert_eq!(sig(2.5e-5), "2.500000e-5");
        assert_eq!(sig(1.2e7), "1.200000e7");
        assert_eq!(pad("γ̇d", 4), "γ̇d  ");
    }
}
