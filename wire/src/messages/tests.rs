use super::*;

/// Every float field of every payload (the [`FloatFields`] tables), set to NaN, +inf or
/// −inf, makes the payload non-finite; the default payload (all zero) is finite; and the
/// tables are complete (as many f64 as the payload's size says).
#[test]
fn every_float_field_of_every_payload_is_checked() {
    fn check<T: Finite + FloatFields + Default>(name: &str, floats: usize) {
        assert!(T::default().is_finite(), "{name}::default()");
        assert_eq!(
            T::FLOAT_FIELDS.len(),
            floats,
            "{name}: a float field is not listed"
        );
        for (field, set) in T::FLOAT_FIELDS {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut m = T::default();
                set(&mut m, bad);
                assert!(!m.is_finite(), "{name}.{field} = {bad} passes");
                // The other fields stay finite: only this one is at fault.
                let mut ok = T::default();
                set(&mut ok, 1.5);
                assert!(ok.is_finite(), "{name}.{field} = 1.5 is rejected");
            }
        }
    }
    // f64 count: the header has one (sim_time_s); the rest as declared.
    check::<PlantState>("PlantState", 6);
    check::<PlantTruth>("PlantTruth", 8);
    check::<WheelTorque>("WheelTorque", 3);
    check::<InnerStatus>("InnerStatus", 7);
    check::<VelocityRef>("VelocityRef", 3);
    check::<OuterStatus>("OuterStatus", 9);
    check::<Control>("Control", 1);
    check::<Ready>("Ready", 1);
}

#[test]
fn non_finite_fields_are_detected() {
    let mut s = PlantState::default();
    assert!(s.is_finite());
    s.wheel_speed[1] = f64::NAN;
    assert!(!s.is_finite());
    let mut t = WheelTorque::default();
    t.torque[0] = f64::INFINITY;
    assert!(!t.is_finite());
}

#[test]
fn schema_names_are_the_mirrors() {
    use prost::Name;
    assert_eq!(PlantState::SCHEMA, wmr::PlantState::full_name());
    assert_eq!(PlantTruth::SCHEMA, wmr::PlantTruth::full_name());
    assert_eq!(WheelTorque::SCHEMA, wmr::WheelTorque::full_name());
    assert_eq!(InnerStatus::SCHEMA, wmr::InnerStatus::full_name());
    assert_eq!(VelocityRef::SCHEMA, wmr::VelocityRef::full_name());
    assert_eq!(OuterStatus::SCHEMA, wmr::OuterStatus::full_name());
    assert_eq!(Control::SCHEMA, wmr::Control::full_name());
}

#[test]
fn sizes_are_fixed() {
    // Sizes are part of the cross-process contract; a change here is a protocol change.
    assert_eq!(std::mem::size_of::<Header>(), 32);
    assert_eq!(std::mem::size_of::<PlantState>(), 72);
    assert_eq!(std::mem::size_of::<WheelTorque>(), 48);
    assert_eq!(std::mem::size_of::<Ready>(), 48);
}
