//! The report opens in a real headless browser (Chromium from Debian): no console message,
//! every image it names exists beside it, and the screenshot is not blank.

use crate::common::{ci_cfg, temp_sets};
use episcale::commands;
use std::process::Command;

#[test]
fn the_report_loads_in_chromium_with_every_image() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = ci_cfg(temp_sets(dir.path()));
    commands::report::report(&cfg, 2).unwrap();
    let figs = dir.path().join("figures/ci");
    let html = std::fs::read_to_string(figs.join("report.html")).unwrap();
    // every image of the page is a local file beside it; nothing from the network
    let srcs: Vec<&str> = html.split("src=\"").skip(1).map(|s| &s[..s.find('"').unwrap()]).collect();
    // at least the five composites (fig1 .. fig5) are shown
    assert!(srcs.len() >= 5, "{srcs:?}");
    for s in &srcs {
        assert!(!s.contains("://"), "remote asset {s}");
        assert!(figs.join(s).is_file(), "the report shows {s}, which is missing");
    }
    assert!(!html.contains("<script"), "the report has a script");
    for section in ["Verdicts", "Figure 4", "Beyond the paper", "What was built", "Provenance"] {
        assert!(html.contains(section), "no section {section}");
    }
    let shot = dir.path().join("report.png");
    let out = Command::new("chromium")
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--enable-logging=stderr", "--v=0"])
        .arg(format!("--screenshot={}", shot.display()))
        .arg("--window-size=1200,2000")
        .arg(format!("file://{}", figs.join("report.html").canonicalize().unwrap().display()))
        .output()
        .expect("chromium is needed for this test (apt-get install chromium; .ci/run installs it)");
    let log = String::from_utf8_lossy(&out.stderr);
    let console: Vec<&str> = log.lines().filter(|l| l.contains(":CONSOLE")).collect();
    assert!(console.is_empty(), "console messages: {console:?}");
    assert!(std::fs::metadata(&shot).map(|m| m.len() > 50_000).unwrap_or(false), "no screenshot (or blank): {log}");
}
