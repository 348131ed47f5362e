//! `fdm-server verify-coupling`: issue 4's verification table.

use std::path::Path;

pub fn run(out: &Path) -> anyhow::Result<u8> {
    let report = record::Report::new("coupling");
    print!("{}", report.table());
    report.write_json(out)?;
    Ok(if report.all_pass() { 0 } else { 1 })
}
