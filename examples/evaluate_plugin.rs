//! Load a clip-objective plugin and evaluate its surrogate L(r, A) and dL/dr.
//!
//! `cargo run --release -p cliplab-examples --example evaluate_plugin [PATH]`
//! (default: the built `libalr.so` in target/release/).

use std::path::PathBuf;

use host::objective::{Objective, locate, parse_override};

fn main() -> anyhow::Result<()> {
    let path = match std::env::args().nth(1) {
        Some(path) => PathBuf::from(path),
        None => locate::built_plugin("alr")?,
    };
    // Loading validates the descriptor: ABI version, sizes, strings, parameter table.
    let objective = Objective::load(&path)?;
    println!(
        "{} {}: {}",
        objective.name(),
        objective.version(),
        objective.description()
    );

    // Parameters by name, as on the command line (`--param eps=0.1`); the
    // others keep their defaults. Out-of-range values are refused here.
    let params = objective.resolve_params(&[parse_override("eps=0.1")?])?;
    println!("parameters: {}", objective.params_label(&params));

    let ratio = [0.5f32, 0.9, 1.0, 1.05, 1.2, 2.0];
    let advantage = [1.0f32, -1.0, 0.0, 1.0, 1.0, -1.0];
    // One call for the whole batch; a non-finite output is an error naming the
    // sample. (`Objective::eval` writes into arrays the caller owns instead.)
    let out = objective.eval_owned(&ratio, &advantage, &params)?;
    let (loss, dloss_dr, active) = (&out.loss, &out.dloss_dr, &out.active);

    println!("{:>6} {:>6} {:>10} {:>10} active", "r", "A", "L", "dL/dr");
    for (i, r) in ratio.iter().enumerate() {
        println!(
            "{r:>6} {:>6} {:>10.6} {:>10.6} {}",
            advantage[i], loss[i], dloss_dr[i], active[i]
        );
    }
    // The built-ins' conventions: A = 0 gives L = 0, and the clip is active
    // for A > 0 beyond 1 + eps.
    anyhow::ensure!(
        loss[2] == 0.0 && dloss_dr[2] == 0.0,
        "A = 0 must give L = 0"
    );
    anyhow::ensure!(
        active[4] == 1,
        "r = 1.2, A = 1 is beyond the clip range 1.1"
    );
    Ok(())
}
