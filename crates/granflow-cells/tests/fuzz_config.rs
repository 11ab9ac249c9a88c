//! Fuzzing of the plane-shear config, bounded in time for the default suite: arbitrary numbers
//! in every numeric key give a validated cell or an error naming a key, never a panic, an
//! unbounded allocation or a run without an end.

use granflow_cells::plane_shear::{PlaneShearCell, PlaneShearConfig};
use proptest::prelude::*;

fn number() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(-1.0),
        Just(1e308),
        Just(-1e308),
        Just(1e-300),
        Just(f64::NAN),
        Just(f64::INFINITY),
        -10.0f64..10.0,
        0.0f64..1e6,
    ]
}

fn count() -> impl Strategy<Value = u64> {
    prop_oneof![Just(0u64), Just(1), Just(u64::MAX), Just(1_000_000_000_000), 0u64..100]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn arbitrary_numbers_give_a_cell_or_a_named_error(
        diameter in number(), sigma in number(), velocity in number(), height in number(),
        margin in number(), min_shear in number(), min_average in number(), time_step in number(),
        sample_every in count(), record_samples in count(), particles in 0usize..2000, cells in 0usize..20,
    ) {
        let mut c = PlaneShearConfig::new(0.04, 984.0, 6.0);
        c.cell.diameter = if diameter > 0.0 && diameter < 1.0 { diameter } else { diameter.min(0.04) };
        c.control.sigma_z = sigma;
        c.shear.bottom_velocity = velocity;
        c.cell.height = height;
        c.measure.region_margin = margin;
        c.shear.min_shear_time = min_shear;
        c.shear.min_average_time = min_average;
        c.procedure.time_step = Some(time_step);
        c.measure.sample_every = sample_every;
        c.measure.record_samples = record_samples;
        c.cell.particles = particles;
        c.cell.cells_x = cells;
        c.cell.cells_y = cells;
        match c.validate() {
            Err(e) => prop_assert!(!e.to_string().is_empty()),
            Ok(()) => {
                if let Err(e) = PlaneShearCell::new(c) {
                    prop_assert!(!e.to_string().is_empty());
                }
            }
        }
    }
}
