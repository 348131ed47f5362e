//! The verification suite as tests: the same cases, references and tolerances as
//! `vtdm verify` (one run of the suite, about 20 s in release mode).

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
        ("rose_dip_peak_p1", 0.01),
        ("rose_sleeper_ripple", 0.05),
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

/// The ripple case tells resolutions apart: at the former default of two modes per sleeper
/// bay (0.3 m) the sleeper-passing ripple is far below the peer's 942 N, while the dip peak
/// is already within its 1 %. If this fails, the ripple case no longer measures the rail's
/// resolution and the default's reason (docs/physics.md, "Mode count") is gone.
#[test]
fn the_ripple_case_rejects_the_coarse_rail() {
    let (ripple, _) = vtdm::verify::rose_sleeper_ripple(0.3).expect("coarse ripple runs");
    assert!(
        ripple < 0.8 * 942.0,
        "ripple at 0.3 m is {ripple} N, expected well below 942 N"
    );
    let (peak, _) = vtdm::verify::rose_dip_peak(0.3).expect("coarse dip runs");
    assert!(
        (peak / 237_260.0 - 1.0).abs() < 0.01,
        "dip peak at 0.3 m is {peak} N"
    );
}
