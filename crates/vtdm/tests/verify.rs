//! The verification suite as tests: the same cases, references and tolerances as
//! `vtdm verify` (one run of the suite, about 10 s in release mode).

use vtdm::verify::run_all;

#[test]
fn verification_suite_passes_with_the_issue_tolerances() {
    let rep = run_all().expect("suite runs");
    let expect: &[(&str, f64)] = &[
        ("static_wheel_load", 0.005),
        ("hertz_compression_125kN", 1e-6),
        ("rail_mode_frequency_k1", 1e-9),
        ("rail_mode_frequency_k10", 1e-9),
        ("pad_only_centre_share", 0.02),
        ("pad_only_deflection", 0.02),
        ("pad_only_moment", 0.02),
        ("static_rail_deflection_series_support", 0.01),
        ("zhai_vs_newmark_peak_force", 0.01),
        ("mode_count_convergence", 0.01),
        ("paper_case_mean_force", 0.02),
        ("paper_case_max_force", 0.12),
    ];
    for (name, tol) in expect {
        let c = rep
            .case(name)
            .unwrap_or_else(|| panic!("case {name} missing"));
        assert_eq!(
            c.tolerance, *tol,
            "{name}: tolerance drifted from the issue's"
        );
        assert!(
            c.rel_error <= *tol,
            "{name}: error {} > {tol} ({c:?})",
            c.rel_error
        );
        assert!(c.pass, "{name} fails: {c:?}");
    }
    let h = rep
        .case("hanging_sleeper_gap_effect")
        .expect("hanging case");
    assert!(h.value > 1.0 && h.pass, "{h:?}");
    assert_eq!(rep.cases.len(), expect.len() + 1);
}
