//! Experiment: misfit of given mechanisms (`NAME k=v,k=v` args) against a recording, per channel.
use diagnose::analysis::Context;
use diagnose::forward::{CASE, REFERENCE, RUN};
use diagnose::mechanism::Mechanism;
use diagnose::sensors::Recording;
use std::collections::BTreeMap;
use vtdm::Scenario;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let sc =
        Scenario::from_file(std::path::Path::new("scenarios/diagnose/paper-site.toml")).unwrap();
    let rec = Recording::read(std::path::Path::new(&a[0])).unwrap();
    let mut ctx = Context::align(&sc, &rec, RUN).unwrap();
    let fl = ctx.correct().unwrap();
    println!(
        "floor {fl:.4} speed {:.4} km/h offset {:.5} s",
        ctx.speed * 3.6,
        ctx.offset
    );
    if let Ok(v) = std::env::var("EVALM_SPEED") {
        ctx.speed = v.parse::<f64>().unwrap() / 3.6;
    }
    if let Ok(v) = std::env::var("EVALM_OFFSET") {
        ctx.offset = v.parse().unwrap();
    }
    let show = |name: &str, p: &[Vec<f64>]| {
        let (m, _) = ctx.misfit(p);
        let t: Vec<String> = ctx
            .channel_terms(p)
            .iter()
            .map(|v| format!("{v:.3}"))
            .collect();
        println!(
            "{name:50} misfit {m:.4} w {:.4} | {}",
            ctx.misfit_weighted(p),
            t.join(" ")
        );
    };
    show("none", &ctx.base_pred);
    println!("gains {:?}", ctx.misfit(&ctx.base_pred).1);
    for m in a[1..].chunks(2) {
        let kv: BTreeMap<String, String> = m[1]
            .split(',')
            .map(|s| {
                let (k, v) = s.split_once('=').unwrap();
                (k.into(), v.into())
            })
            .collect();
        let mech = Mechanism::from_params(&m[0], &kv).unwrap();
        let p = ctx.predict(&mech).unwrap();
        show(&format!("RUN+corr {} {}", m[0], m[1]), &p);
        if std::env::var("EVALM_FINE").is_ok() {
            let p = ctx.predict_at(&mech, &REFERENCE, ctx.offset).unwrap();
            show(&format!("REFERENCE {} {}", m[0], m[1]), &p);
            let p = ctx.predict_at(&mech, &CASE, ctx.offset).unwrap();
            show(&format!("CASE {} {}", m[0], m[1]), &p);
        }
    }
}
