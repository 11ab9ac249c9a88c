//! Finite but absurd `dem run` configs (the "absurd config" sweep): each is refused before any
//! particle is inserted or stepped, by an error that names the key and its valid range; the
//! shipped examples still build.

use granflow_dem::config::RunConfig;

/// A small `dem run` config: 20 spheres of 4 mm in a 0.1 m box (periodic in x, y), a floor and
/// a lid, the given `[contact]` table and `extra` keys appended to the file's top.
fn config(contact: &str, walls: &str) -> String {
    format!(
        "gravity = [0.0, 0.0, -9.81]\n\
         [domain]\nlo = [0.0, 0.0, 0.0]\nhi = [0.1, 0.1, 0.1]\nperiodic = [true, true, false]\n\
         [[materials]]\ndensity = 2500.0\nyoungs_modulus = 6.0e10\npoisson_ratio = 0.23\nfriction = 0.3\nrestitution = 0.9\n\
         [contact]\n{contact}\n\
         {walls}\n\
         [particles]\nsource = \"random\"\nseed = 3\nclasses = [{{ diameter = 0.004, count = 20 }}]\n\
         [run]\nsteps = 20\nsafety_factor = 0.25\n"
    )
}

const HOOKE: &str = "law = \"hooke\"\nkn = 2e5\ngamma_n = 50.0\nfriction = 0.5";
const FLOOR: &str = "[[walls]]\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nfriction = 0.5";

fn refused(text: &str) -> String {
    let cfg: RunConfig = toml::from_str(text).expect("parse");
    match cfg.build(None) {
        Ok(_) => panic!("an absurd value must be refused:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn builds(text: &str) {
    let cfg: RunConfig = toml::from_str(text).expect("parse");
    let mut sim = cfg.build(None).expect("build");
    sim.run(5).expect("run");
}

#[test]
fn the_test_config_and_the_shipped_examples_build() {
    builds(&config(HOOKE, FLOOR));
    builds(&config("law = \"hertz-mindlin\"\ndamping = \"pfc\"", FLOOR));
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/dem/");
    for name in ["granular-gas.toml", "settling-polydisperse.toml", "settling-angular.toml"] {
        let text = std::fs::read_to_string(format!("{dir}{name}")).expect("example");
        let cfg: RunConfig = toml::from_str(&text).expect("parse example");
        cfg.build(None).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn a_clumps_section_is_checked_before_anything_is_built() {
    let base = config(HOOKE, FLOOR);
    let e = refused(&format!("{base}\n[clumps]\nfraction = 1.2\n"));
    assert!(e.contains("clumps.fraction") && e.contains("[0, 1]"), "{e}");
    let e = refused(&format!("{base}\n[clumps]\nfraction = 0.5\ntemplate = \"tetrahedron\"\n"));
    assert!(e.contains("clumps.template") && e.contains("thesis-angular"), "{e}");
    let e = refused(&format!(
        "{base}\n[clumps]\nfraction = 0.5\ntemplate = \"apart\"\nspheres = [{{ center = [0, 0, 0], radius = 0.5 }}, {{ center = [3, 0, 0], radius = 0.5 }}]\n"
    ));
    assert!(e.contains("clumps.spheres[1]") && e.contains("connected"), "{e}");
    let text = format!("{base}\n[clumps]\nfraction = 0.5\n");
    let cfg: RunConfig = toml::from_str(&text).unwrap();
    let sim = cfg.build(None).unwrap();
    let spheres = sim.particles.len() - 3 * sim.bodies().len();
    assert!(!sim.bodies().is_empty() && spheres > 0, "half the spheres become clumps");
}

/// Sweep finding 4: calibrated damping with ε = 1e-300 hung in `tsuji_alpha`.
#[test]
fn calibrated_restitution_below_the_floor_is_refused_naming_the_material() {
    let text = config("law = \"hertz-mindlin\"\ndamping = \"calibrated\"", FLOOR)
        .replace("restitution = 0.9", "restitution = 1e-300");
    let e = refused(&text);
    assert!(
        e.contains("materials[0].restitution") && e.contains("[0.01, 1]") && e.contains("calibrated"),
        "{e}"
    );
}

/// Sweep finding 5: hooke γn = 1e308 ran to a summary with a null kinetic energy.
#[test]
fn hooke_gamma_n_above_ten_times_critical_is_refused() {
    let e = refused(&config(&HOOKE.replace("gamma_n = 50.0", "gamma_n = 1e308"), FLOOR));
    assert!(e.contains("contact.gamma_n") && e.contains("critical damping") && e.contains("1e308"), "{e}");
}

/// Sweep finding 9: hooke γt, kt and μ had no upper bound.
#[test]
fn hooke_gamma_t_kt_and_friction_are_bounded() {
    let e = refused(&config(&format!("{HOOKE}\ngamma_t = 1e308"), FLOOR));
    assert!(e.contains("contact.gamma_t") && e.contains("critical damping"), "{e}");
    let e = refused(&config(&format!("{HOOKE}\nkt = 1e308"), FLOOR));
    assert!(e.contains("contact.kt") && e.contains("[0, 200000]"), "{e}");
    let e = refused(&config(&HOOKE.replace("friction = 0.5", "friction = 1e308"), FLOOR));
    assert!(e.contains("contact.friction") && e.contains("[0, 100]"), "{e}");
}

/// Sweep finding 6: a 1e308 m box was accepted.
#[test]
fn domain_coordinates_beyond_a_million_metres_are_refused() {
    let e = refused(&config(HOOKE, FLOOR).replace("hi = [0.1, 0.1, 0.1]", "hi = [1e308, 0.1, 0.1]"));
    assert!(e.contains("domain.hi[0]") && e.contains("[-1000000, 1000000] m"), "{e}");
    let e = refused(&config(HOOKE, FLOOR).replace("lo = [0.0, 0.0, 0.0]", "lo = [0.0, 0.0, -2e6]"));
    assert!(e.contains("domain.lo[2]"), "{e}");
}

/// Sweep finding 7: a floor at z = -1e308 was accepted.
#[test]
fn a_wall_far_outside_the_domain_is_refused() {
    let e = refused(&config(HOOKE, &FLOOR.replace("point = [0.0, 0.0, 0.0]", "point = [0.0, 0.0, -5.0]")));
    assert!(e.contains("walls[0].point") && e.contains("[-0.1, 0.2] m"), "{e}");
    // Every component is bounded like a domain corner, in the plane too.
    for point in ["[0.0, 0.0, -1e308]", "[1e308, 0.0, 0.0]"] {
        let e = refused(&config(HOOKE, &FLOOR.replace("[0.0, 0.0, 0.0]", point)));
        assert!(e.contains("walls[0].point[") && e.contains("[-1000000, 1000000]"), "{e}");
    }
    // In-plane components do not otherwise matter; one box length outside is still accepted.
    builds(&config(HOOKE, &FLOOR.replace("point = [0.0, 0.0, 0.0]", "point = [1e5, -3.0, -0.1]")));
}

/// Sweep finding 8: wall friction had no upper bound.
#[test]
fn wall_friction_above_100_is_refused() {
    let e = refused(&config(HOOKE, &FLOOR.replace("friction = 0.5", "friction = 1e308")));
    assert!(e.contains("walls[0].friction") && e.contains("[0, 100]"), "{e}");
}

/// Cosmetic sweep note: 1e308 was printed with 309 digits.
#[test]
fn huge_values_are_printed_in_scientific_notation() {
    let e = refused(&config(HOOKE, FLOOR).replace("density = 2500.0", "density = 1e308"));
    assert!(e.contains("materials[0].density = 1e308"), "{e}");
    assert!(e.len() < 200, "{e}");
}
