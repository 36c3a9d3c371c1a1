//! Every claim rule of paper.toml calibrated against its null (src/calibration.rs): a current
//! rule's false-positive rate stays within three binomial standard errors of its nominal rate;
//! the two rules that were replaced fail that, which is why they were replaced; the
//! alternatives are detected more often than the null.

use episcale::calibration::{windows, CalibrationRow};
use std::collections::BTreeMap;

fn config() -> episcale::config::Config {
    episcale::config::load(std::path::Path::new("paper.toml"), Some("verdict"), &[]).unwrap().config
}

fn claims() -> BTreeMap<String, episcale::config::Claim> {
    config().claims
}

/// The verdict preset's calibration table.
fn table(claims: &BTreeMap<String, episcale::config::Claim>, draws: usize, seed: u64) -> Vec<CalibrationRow> {
    episcale::calibration::table(claims, &windows(&config()), draws, seed)
}

#[test]
fn the_calibration_draws_on_the_windows_the_panels_trust() {
    // what the committed r(d) panels of the verdict preset trust, window by window
    let w = windows(&config());
    for panel in ["fig4d", "fig5a", "fig5c"] {
        let path = format!("figures/verdict/{panel}.json");
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        let d = v["curves"]["d"].as_array().unwrap();
        let ok = v["curves"]["enough_windows"].as_array().unwrap();
        let trusted: Vec<f64> =
            d.iter().zip(ok).filter(|(_, t)| t.as_bool().unwrap()).map(|(x, _)| x.as_f64().unwrap()).collect();
        assert_eq!(w[panel], trusted, "{path}");
    }
}

#[test]
fn every_current_rule_keeps_its_level_and_the_replaced_ones_do_not() {
    // 1000 draws a row: the binomial SE at a nominal 2.5 % is 0.49 %, so 2.5 % and 5 % differ by
    // 5 SE, and 3 SE above nominal (4 %) is the failing line (`check` writes the table from 2000)
    let rows = table(&claims(), 1000, 2029);
    print!("{}", episcale::commands::calibration_table(&rows, true));
    assert!(rows.len() >= 20, "{} rows", rows.len());
    for r in &rows {
        if r.current {
            assert!(
                r.calibrated,
                "{} ({}) under '{}': {:.4} against {:.3}",
                r.claim, r.rule, r.null, r.false_positive, r.nominal
            );
        }
        if let (Some(p), true) = (r.power, r.current) {
            // an alternative the rule cannot tell from its null would make the rule useless
            assert!(p > 4.0 * r.nominal, "{} ({}): power {p:.3} against '{}'", r.claim, r.rule, r.alternative);
        }
    }
    // every simulated claim's current rule has a row
    for (name, c) in claims() {
        if !matches!(c.statistic, episcale::config::Statistic::ExpKeyNumber { .. }) {
            assert!(rows.iter().any(|r| r.claim == name && r.current), "{name} has no calibration row");
        }
    }
    let revised = |claim: &str| rows.iter().find(|r| r.claim == claim && !r.current).unwrap();
    assert!(
        !revised("sq_peak").calibrated,
        "the argmax contrast on a flat S(q): {:.3}",
        revised("sq_peak").false_positive
    );
    assert!(revised("sq_peak").false_positive > 0.3);
    assert!(!revised("low_packing_segregation").calibrated);
    assert!(revised("low_packing_segregation").false_positive > 0.9, "finite under shuffled labels");
    // Holm keeps the family-wise error rate
    let holm = rows.iter().find(|r| r.rule == "holm").unwrap();
    assert!(holm.calibrated, "{holm:?}");
}

#[test]
fn the_table_is_deterministic() {
    let c = claims();
    assert_eq!(table(&c, 200, 7), table(&c, 200, 7));
}

#[test]
fn a_claim_whose_rule_fails_its_calibration_decides_nothing() {
    use episcale::analysis::verdict::Verdict;
    let claims = claims();
    let c = &claims["sq_wavelength"];
    let mut row = episcale::claims::failed_row("sq_wavelength", c, "x");
    row.verdict = Verdict::Reproduced;
    row.holm = Some(Verdict::Reproduced);
    row.reason = "inside the band".into();
    let cal = |calibrated: bool| episcale::calibration::CalibrationRow {
        claim: "sq_wavelength".into(),
        rule: "near".into(),
        current: true,
        null: "the peak at the band's edge (9 D)".into(),
        draws: 2000,
        false_verdict: Verdict::Reproduced,
        nominal: 0.025,
        false_positive: if calibrated { 0.02 } else { 0.0365 },
        alternative: String::new(),
        power: None,
        errors: 0,
        calibrated,
    };
    let mut rows = vec![(row.clone(), 0.0)];
    episcale::commands::apply_calibration(&mut rows, &[cal(true)]);
    assert_eq!(rows[0].0.verdict, Verdict::Reproduced);
    episcale::commands::apply_calibration(&mut rows, &[cal(false)]);
    assert_eq!((rows[0].0.verdict, rows[0].0.holm), (Verdict::Unresolved, Some(Verdict::Unresolved)));
    assert!(rows[0].0.reason.contains("fails its calibration") && rows[0].0.reason.contains("would say reproduced"));
}
