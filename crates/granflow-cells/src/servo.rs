//! Stress control of a rigid boundary layer: the servo law of thesis Eq. 3.4 (PFC3D User's
//! Manual 2008) on a wall above the top layer of a shear cell, as App. A.1 arranges it.
//!
//! Eq. 3.4: u = f_R A_h / (Δt K_sum) · (σ_m − σ_a), with σ_a the applied vertical stress,
//! σ_m = F/A_h the measured one, A_h the horizontal area, Δt the time step, K_sum the sum of the
//! normal contact stiffnesses of the controlled contacts and f_R a relaxation factor. The
//! displacement per step u Δt = f_R (F − F_a)/K_sum is one Newton step towards F = F_a on the
//! linearised contacts: f_R = 1 corrects the whole force error in one step if nothing else
//! moves, f_R < 1 lags, f_R > 1 overshoots; the range accepted is (0, 2) (stable on a linear
//! spring), usual values 0.1 … 1 (App. A.1 uses 1.0; the PFC3D manual suggests 0.5).
//!
//! The servo drives any rigid boundary group along a coordinate axis ([`Axis`]; z by default,
//! as the plane-shear top layer needs). The ring shear cell's top plate has its own law, Eq. 3.7
//! ([`PlateServo`]: a velocity proportional to the relative stress error, clamped).
//!
//! # Arrangement (thesis Sec. 3.2.1, App. A.1)
//! The top layer of boundary spheres moves rigidly in z as one free body (App. A.1 frees the
//! top spheres in z and sets them all to their average velocity every step, which makes them
//! one body of mass M = Σ m) between the flowing spheres below and a servo wall above; the wall
//! moves relative to the layer by Eq. 3.4 applied to its own contacts with the layer spheres.
//! The engine touches walls with free spheres only, so the wall–layer contacts are evaluated
//! here: all N layer spheres (radius R) sit at one height, so each carries the same Hertz force
//! (4/3) E* √R δ^{3/2} (thesis Eq. 3.1a–3.2a with R̃ = 2R for a plane; E* of the sphere's own
//! material, as PFC3D uses the ball's properties) with tangent stiffness 2E*√(Rδ); K_sum is N
//! times it. The layer obeys M dV/dt = F_p − F_w (F_p from the flowing spheres, F_w from the
//! wall), integrated by velocity Verlet around the engine's step.
//!
//! With the layer rigid, nothing but the servo changes the wall–layer overlap, so with f_R = 1
//! the wall force stays at σ_a A_h to round-off: the arrangement is a piston of mass M under
//! the constant load σ_a A_h, and by the layer's momentum balance the time-averaged load of the
//! flowing spheres on it equals σ_a A_h in a steady state. These contacts are undamped (there is
//! nothing for damping to act on).
//!
//! Applying Eq. 3.4 to the layer itself (no wall) was tried and dropped: its gain changes with
//! K_sum at every step, so a steady gap only requires the 1/K_sum-weighted mean of the load to
//! equal σ_a; load and stiffness rise together, and the plain mean came out 13 % above σ_a in
//! thesis case C and 43 % above in dense flow at 100 kPa (docs/plane-shear.md).

use serde::{Deserialize, Serialize};

use granflow_dem::GroupId;
use granflow_dem::Simulation;
use granflow_dem::error::{DemError, check_range};

/// Gains of the servo.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoParams {
    /// Relaxation factor f_R of Eq. 3.4, dimensionless, in [10⁻³, 2); default 1.0 (App. A.1).
    #[serde(default = "one")]
    pub relaxation_factor: f64,
}

fn one() -> f64 {
    1.0
}

impl Default for ServoParams {
    fn default() -> Self {
        Self { relaxation_factor: 1.0 }
    }
}

impl ServoParams {
    /// Checks the ranges; `name` prefixes the field names in errors.
    pub fn validate(&self, name: &str) -> Result<(), DemError> {
        // Below 10⁻³ the servo corrects less than a thousandth of its error per step (no control);
        // at 2 and above the relaxation over-corrects and diverges.
        check_range(&format!("{name}.relaxation_factor"), self.relaxation_factor, 1e-3, 2.0, false, true)
    }
}

/// N identical Hertz sphere–plane contacts (the virtual servo wall on the layer spheres).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HertzPlane {
    /// Number of spheres N.
    pub spheres: f64,
    /// Effective modulus E*, Pa.
    pub e_star: f64,
    /// Sphere radius R, m.
    pub radius: f64,
}

impl HertzPlane {
    /// Total force N (4/3) E* √R δ^{3/2} at overlap δ (thesis Eq. 3.1a, 3.2a), N.
    pub fn force(&self, overlap: f64) -> f64 {
        let d = overlap.max(0.0);
        self.spheres * 4.0 / 3.0 * self.e_star * (self.radius * d).sqrt() * d
    }

    /// Total tangent stiffness N · 2E*√(Rδ) (the K_sum of Eq. 3.4), N/m.
    pub fn stiffness(&self, overlap: f64) -> f64 {
        self.spheres * 2.0 * self.e_star * (self.radius * overlap.max(0.0)).sqrt()
    }

    /// The overlap at which the total force is `force` (Newton iterations on δ, using only
    /// products and square roots so that the result scales exactly with the geometry).
    pub fn overlap_for(&self, force: f64) -> f64 {
        if force <= 0.0 {
            return 0.0;
        }
        let mut d = 1e-3 * self.radius;
        for _ in 0..200 {
            let next = d - (self.force(d) - force) / self.stiffness(d);
            let next = if next <= 0.0 { 0.5 * d } else { next };
            if next == d {
                break;
            }
            d = next;
        }
        d
    }
}

/// A coordinate axis, the direction along which a servo moves its boundary group.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// x.
    X,
    /// y.
    Y,
    /// z (the plane-shear top layer).
    #[default]
    Z,
}

impl Axis {
    /// Component index (0, 1, 2).
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// State of the stress servo on a rigid boundary group (module documentation): the group is
/// pressed along −`axis` by the virtual servo wall and pushed along +`axis` by the flowing
/// spheres, and moves along `axis` only.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StressServo {
    /// The axis along which the group moves (z for the plane-shear cell's top layer).
    pub axis: Axis,
    /// Gains.
    pub params: ServoParams,
    /// Applied vertical stress σ_a, Pa.
    pub applied_stress: f64,
    /// Horizontal area A_h, m².
    pub area: f64,
    /// Mass of the top layer M, kg.
    pub layer_mass: f64,
    /// Virtual wall–layer contacts.
    pub wall: HertzPlane,
    /// Wall–layer overlap δ_w, m.
    pub wall_overlap: f64,
    /// Layer velocity along the axis, m/s.
    pub layer_velocity: f64,
    /// Force of the flowing spheres on the layer along +axis at the last force pass, N.
    pub layer_force: f64,
    /// Stress σ_m = F_w/A_h the servo wall measured at the last step, Pa.
    pub measured_stress: f64,
    /// The half-step velocity in use for the current step, m/s.
    half_velocity: f64,
}

impl StressServo {
    /// A servo holding `applied_stress` (Pa) on the top layer of `layer_spheres` spheres of
    /// radius `radius`, total mass `layer_mass`, in a box of horizontal area `area`; `e_star`
    /// is the effective modulus of a sphere–plane contact. The wall starts at the overlap
    /// carrying σ_a A_h, the layer at rest. The servo acts along z; [`StressServo::along`]
    /// chooses another axis.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        params: ServoParams,
        applied_stress: f64,
        area: f64,
        layer_mass: f64,
        layer_spheres: usize,
        radius: f64,
        e_star: f64,
    ) -> Result<Self, DemError> {
        params.validate("control.servo")?;
        check_range("control.sigma_z", applied_stress, 0.0, f64::INFINITY, true, true)?;
        let wall = HertzPlane { spheres: layer_spheres as f64, e_star, radius };
        Ok(Self {
            axis: Axis::Z,
            params,
            applied_stress,
            area,
            layer_mass,
            wall,
            wall_overlap: wall.overlap_for(applied_stress * area),
            layer_velocity: 0.0,
            layer_force: 0.0,
            measured_stress: 0.0,
            half_velocity: 0.0,
        })
    }

    /// The same servo acting along `axis` (the group's motion and the load it reads).
    pub fn along(mut self, axis: Axis) -> Self {
        self.axis = axis;
        self
    }

    /// Force of the wall on the layer, N (along −axis positive).
    pub fn wall_force(&self) -> f64 {
        self.wall.force(self.wall_overlap)
    }

    /// Sets the group's velocity for the coming step and moves the servo wall (call before
    /// `Simulation::step`).
    pub fn before_step(&mut self, sim: &mut Simulation, top: GroupId) -> Result<(), DemError> {
        let dt = sim.time_step();
        let fa = self.applied_stress * self.area;
        let fw = self.wall_force();
        self.measured_stress = fw / self.area;
        // Velocity Verlet, first half kick of the layer.
        self.half_velocity = self.layer_velocity + 0.5 * dt * (self.layer_force - fw) / self.layer_mass;
        // Eq. 3.4 for the wall relative to the layer: the overlap changes by
        // −u_r Δt = −f_R (F_w − F_a)/K_sum. A step that would take the wall off the layer (only
        // possible for f_R > 1.5 far from F_a) halves the overlap instead.
        let k = self.wall.stiffness(self.wall_overlap);
        let next = if k > 0.0 {
            self.wall_overlap - self.params.relaxation_factor * (fw - fa) / k
        } else {
            self.wall.overlap_for(fa)
        };
        self.wall_overlap = if next > 0.0 { next } else { 0.5 * self.wall_overlap };
        let mut velocity = [0.0; 3];
        velocity[self.axis.index()] = self.half_velocity;
        sim.set_group_velocity(top, velocity, [0.0; 3])
    }

    /// Reads the layer's new load and completes the layer's velocity (call after the step).
    pub fn after_step(&mut self, sim: &Simulation, top: GroupId) {
        let dt = sim.time_step();
        self.layer_force = sim.group_load(top).force[self.axis.index()];
        self.layer_velocity =
            self.half_velocity + 0.5 * dt * (self.layer_force - self.wall_force()) / self.layer_mass;
    }

    /// Records the layer load without moving anything (before the first servo step).
    pub fn observe(&mut self, sim: &Simulation, top: GroupId) {
        self.layer_force = sim.group_load(top).force[self.axis.index()];
    }
}

/// The ring-shear servo of thesis Eq. 3.7 (modified from Campbell 2005; App. A.4 `servo`):
/// the top plate moves along z at
/// u_Z = f_s ω_z R min((σ_Z^m − σ_Z^a)/σ_Z^a, (σ_Z^m − σ_Z^a)/|σ_Z^m − σ_Z^a|),
/// with σ_Z^m = F_SC/A_h the measured stress on the plate (its z load over its horizontal area),
/// σ_Z^a the applied one, ω_z the bottom plate's prescribed angular velocity and R the mean
/// radius. The `min` of the listing is a clamp: App. A.4 takes f_s ω_z R times the relative
/// error where |error| < 1 and times its sign elsewhere, so that the plate never moves faster
/// than f_s ω_z R; this is what is implemented (the printed `min` would, for a negative error
/// below −1, give the error itself). In a steady state the plate's mean velocity is zero, so
/// the time mean of the (clamped) relative error is zero: σ_Z^m averages to σ_Z^a while the
/// error stays inside the clamp.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlateServo {
    /// Applied stress σ_Z^a, Pa (> 0).
    pub applied_stress: f64,
    /// Horizontal area A_h of the plate, m².
    pub area: f64,
    /// Speed scale f_s ω_z R, m/s (> 0): the plate's speed at a relative error of ±1.
    pub speed: f64,
    /// σ_Z^m at the last force pass, Pa.
    pub measured_stress: f64,
    /// The plate velocity u_Z set for the current step, m/s.
    pub velocity: f64,
}

impl PlateServo {
    /// A servo holding `applied_stress` (Pa) on a plate of area `area` (m²) with the speed scale
    /// f_s ω_z R = `coefficient` × |`angular_velocity`| × `mean_radius`.
    pub fn new(
        applied_stress: f64,
        area: f64,
        coefficient: f64,
        angular_velocity: f64,
        mean_radius: f64,
    ) -> Result<Self, DemError> {
        check_range("control.sigma_z", applied_stress, 0.0, f64::INFINITY, true, true)?;
        let speed = coefficient * angular_velocity.abs() * mean_radius;
        check_range(
            "control.servo_coefficient × |shear.angular_velocity| × R",
            speed,
            0.0,
            f64::INFINITY,
            true,
            true,
        )?;
        Ok(Self { applied_stress, area, speed, measured_stress: 0.0, velocity: 0.0 })
    }

    /// u_Z of Eq. 3.7 for a measured stress `measured` (Pa), m/s (positive: upwards, away from
    /// the sample).
    pub fn plate_velocity(&self, measured: f64) -> f64 {
        let error = (measured - self.applied_stress) / self.applied_stress;
        self.speed * error.clamp(-1.0, 1.0)
    }

    /// Reads the plate's z load from the last force pass and sets its velocity for the coming
    /// step (translation along z only, no rotation: the top plate is held against rotation).
    pub fn before_step(&mut self, sim: &mut Simulation, plate: GroupId) -> Result<(), DemError> {
        self.measured_stress = sim.group_load(plate).force[2] / self.area;
        self.velocity = self.plate_velocity(self.measured_stress);
        sim.set_group_velocity(plate, [0.0, 0.0, self.velocity], [0.0; 3])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plate_servo_follows_eq_3_7_and_clamps_at_its_speed_scale() {
        // f_s ω_z R = 4.25 × 20 × 0.15 = 12.75 m/s (App. A.4).
        let s = PlateServo::new(150e3, 0.0377, 4.25, 20.0, 0.15).unwrap();
        assert!((s.speed - 12.75).abs() < 1e-12);
        // 1 % too high: up at 1 % of the scale; twice the stress or more: the full scale.
        assert!((s.plate_velocity(151.5e3) - 0.1275).abs() < 1e-12);
        assert_eq!(s.plate_velocity(300e3), 12.75);
        assert_eq!(s.plate_velocity(1e9), 12.75);
        // No load: down at the full scale; at the applied stress: at rest.
        assert_eq!(s.plate_velocity(0.0), -12.75);
        assert_eq!(s.plate_velocity(150e3), 0.0);
        assert!(PlateServo::new(-1.0, 1.0, 1.0, 1.0, 1.0).is_err());
    }

    #[test]
    fn hertz_plane_inverse_and_stiffness() {
        let h = HertzPlane { spheres: 81.0, e_star: 1.837e9, radius: 0.02 };
        let f = 984.0 * 0.36 * 0.36;
        let d = h.overlap_for(f);
        assert!((h.force(d) / f - 1.0).abs() < 1e-14, "{}", h.force(d));
        // Tangent stiffness = dF/dδ (central difference).
        let e = 1e-6 * d;
        let fd = (h.force(d + e) - h.force(d - e)) / (2.0 * e);
        assert!((h.stiffness(d) / fd - 1.0).abs() < 1e-8);
        assert_eq!(h.overlap_for(0.0), 0.0);
    }

    #[test]
    fn a_servo_along_x_moves_its_group_along_x_and_reads_the_x_load() {
        use granflow_dem::{Domain, Material, Motion, ParticleSpec, SimConfig};
        let domain = Domain { lo: [0.0; 3], hi: [0.4, 0.4, 0.4], periodic: [false; 3] };
        let mut sim = Simulation::new(SimConfig::new(domain, Material::thesis_table_3_1(), 0.04)).unwrap();
        let plate = sim.add_group("plate", Motion::Prescribed, [0.2, 0.2, 0.2]);
        let mut s = ParticleSpec::new([0.2, 0.2, 0.2], 0.02);
        s.group = plate;
        sim.add_particle(s).unwrap();
        sim.add_particle(ParticleSpec::new([0.239, 0.2, 0.2], 0.02)).unwrap();
        sim.set_time_step(1e-6).unwrap();
        sim.setup().unwrap();
        let mut servo =
            StressServo::new(ServoParams::default(), 1000.0, 0.01, 0.1, 1, 0.02, 1e9).unwrap().along(Axis::X);
        servo.observe(&sim, plate);
        // The free sphere at +x overlaps the plate sphere: it pushes the plate along −x.
        assert!(servo.layer_force < 0.0, "{}", servo.layer_force);
        servo.before_step(&mut sim, plate).unwrap();
        let g = &sim.groups()[plate as usize];
        assert!(g.velocity[0] < 0.0 && g.velocity[1] == 0.0 && g.velocity[2] == 0.0, "{:?}", g.velocity);
    }
}
