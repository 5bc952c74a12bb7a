//! The flight of the mission (thesis §2.4, eq. 2.19–2.20; MODEL.md "Mission and covector")
//! against physics and MODEL.md's figures.

use nalgebra::Vector3;
use slewcal::mission::{fly, solve_for_range, FlightSpec, MissionError};
use slewcal::model::earth::{Earth, Geodetic};
use slewcal::model::gravity::GravityModel;
use slewcal::scenario::Scenario;

fn spec() -> FlightSpec {
    Scenario::default().flight_spec()
}

/// During the coast only gravity acts, so in the inertial frame the energy `½|v_I|² − W(x)`
/// (`W = μ/|x|` for the point mass) and the angular momentum `x × v_I` about the Earth's axis
/// are conserved (for the point mass the whole vector); `v_I = v_E + Ω×x` and at a fixed time the I and E
/// components differ by one rotation, which leaves |·| and the z-component unchanged.
#[test]
fn xval_coast_conserves_inertial_energy_and_angular_momentum() {
    // The point mass conserves the energy and the whole angular momentum; the normal field,
    // symmetric about the polar axis, the energy and its polar component h_z (its J₂ turns h).
    for earth in [Earth::point_mass(), Earth::default()] {
        let flight = fly(&earth, &spec(), 75.0).unwrap();
        let w = earth.omega_ie_e();
        let invariants = |t: f64| {
            let s = flight.sample(t);
            let v_i = s.v_e + w.cross(&s.x_e);
            let energy =
                0.5 * v_i.norm_squared() - earth.gravity.potential_m2_s2(earth.mu_m3_s2, &s.x_e);
            let h = s.x_e.cross(&v_i);
            (energy, h.z, h.norm())
        };
        let t_bo = flight.burnout().t_s;
        let t_f = flight.flight_time_s();
        let (e0, hz0, h0) = invariants(t_bo + 1e-6);
        let mut worst = (0.0f64, 0.0f64, 0.0f64);
        for k in 0..=200 {
            // Nodes and points between them (the dense output is checked too).
            let t = t_bo + 1e-6 + (t_f - t_bo - 2e-6) * k as f64 / 200.0;
            let (e, hz, h) = invariants(t);
            worst.0 = worst.0.max(((e - e0) / e0).abs());
            worst.1 = worst.1.max(((hz - hz0) / hz0).abs());
            worst.2 = worst.2.max(((h - h0) / h0).abs());
        }
        let what = earth.gravity.name();
        assert!(worst.0 < 1e-10, "{what}: energy drift {:e}", worst.0);
        assert!(worst.1 < 1e-10, "{what}: h_z drift {:e}", worst.1);
        match earth.gravity {
            GravityModel::PointMass => {
                assert!(worst.2 < 1e-10, "{what}: |h| drift {:e}", worst.2)
            }
            // J₂'s torque turns the orbit plane: |h| moves, by far more than the integration's
            // error.
            GravityModel::Normal => assert!(worst.2 > 1e-7, "{what}: |h| drift {:e}", worst.2),
        }
        // ... while during the boost the thrust does work.
        let (e_mid, _, _) = invariants(0.5 * t_bo);
        assert!(e0 - e_mid > 1e6, "thrust adds energy");
    }
}

/// MODEL.md: with the defaults the solved launch elevation is near 75° and the flight lasts
/// about 444 s (burnout near 33 s at about 2.36 km/s).
#[test]
fn xval_default_mission_matches_model_md() {
    let earth = Earth::default();
    let f = solve_for_range(&earth, &spec(), 650_000.0, 0.1).unwrap();
    assert!(
        (f.elevation_deg - 75.0).abs() < 0.1,
        "elevation {}",
        f.elevation_deg
    );
    assert!(
        (f.flight_time_s() - 444.0).abs() < 5.0,
        "flight time {}",
        f.flight_time_s()
    );
    assert!(
        (f.burnout().t_s - 33.0).abs() < 1.0,
        "burnout {}",
        f.burnout().t_s
    );
    assert!((f.burnout().v_e.norm() - 2360.0).abs() < 20.0);
    // Burnout and impact are events, located on the altitude, not the nearest step.
    let bo = slewcal::model::earth::ecef_to_geodetic(&f.burnout().x_e).height_m;
    let imp = slewcal::model::earth::ecef_to_geodetic(&f.impact().x_e).height_m;
    assert!((bo - 30_000.0).abs() < 1e-3, "burnout altitude {bo}");
    assert!(imp.abs() < 1e-3, "impact altitude {imp}");
}

#[test]
fn prop_solve_for_range_hits_the_requested_range() {
    let earth = Earth::default();
    for range in [200_000.0, 650_000.0, 1_000_000.0] {
        let f = solve_for_range(&earth, &spec(), range, 0.1).unwrap();
        assert!(
            (f.ground_range_m() - range).abs() < 1.0,
            "{range}: {}",
            f.ground_range_m()
        );
    }
}

#[test]
fn prop_unreachable_range_is_a_clear_error() {
    let earth = Earth::default();
    // Below the range of a (nearly) vertical launch, and beyond what the boost can give.
    // (no geodesic is longer than half a meridian, ≈ 20 004 km).
    for range in [1_000.0, 21_000_000.0] {
        let err = solve_for_range(&earth, &spec(), range, 0.1).unwrap_err();
        match &err {
            MissionError::Unreachable { min_m, max_m, .. } => {
                assert!(*min_m > 1_000.0 && *min_m < 50_000.0, "{err}");
                assert!(*max_m > 1_000_000.0, "{err}");
            }
            other => panic!("{other}"),
        }
        let text = err.to_string();
        assert!(
            text.contains("cannot be reached") && text.contains("reachable"),
            "{text}"
        );
    }
}

/// The ground range is converged to 1 m: a ten times smaller largest step changes it by
/// less than that.
#[test]
fn prop_ground_range_is_converged_to_one_metre() {
    let earth = Earth::default();
    let coarse = fly(&earth, &spec(), 75.0).unwrap();
    let fine = fly(
        &earth,
        &FlightSpec {
            step_s: spec().step_s / 10.0,
            ..spec()
        },
        75.0,
    )
    .unwrap();
    let d = (coarse.ground_range_m() - fine.ground_range_m()).abs();
    assert!(d < 1.0, "range changes by {d} m");
    assert!((coarse.flight_time_s() - fine.flight_time_s()).abs() < 1e-3);
}

/// The geodesic range is Karney's: spot-check against a known value of that algorithm
/// (geographiclib-rs's documentation example, Los Angeles–Tallinn).
#[test]
fn xval_geodesic_range_known_value() {
    let a = Geodetic::from_degrees(34.095925, -118.2884237, 0.0);
    let b = Geodetic::from_degrees(59.4323439, 24.7341649, 0.0);
    let s = slewcal::mission::geodesic_range_m(&a, &b);
    assert!((s - 9_094_718.727_511_38).abs() < 1e-3, "{s}");
    let _ = Vector3::<f64>::zeros();
}
