//! The paper's polishing experiment (§11, `docs/polish-sphere.md`): runs it, writes the
//! MCAP log and prints a summary.
//!
//! ```text
//! cargo run --release --example polish_sphere -- [--out PATH] [--controller computed_torque|augmented_pd]
//!     [--integrator adams|rk45|rk23] [--rtol X] [--atol X] [--gamma X] [--t-end X]
//! ```

use std::process::ExitCode;

use hfmc::sim::scenarios::{ControllerKind, IntegratorKind, PolishSphere};

fn usage() -> &'static str {
    "usage: polish_sphere [--out PATH] [--controller computed_torque|augmented_pd] \
     [--integrator adams|rk45|rk23] [--rtol X] [--atol X] [--gamma X] [--t-end X]"
}

fn parse() -> Result<(PolishSphere, String), String> {
    let mut cfg = PolishSphere::default();
    let mut out = "polish_sphere.mcap".to_string();
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        if flag == "-h" || flag == "--help" {
            return Err(usage().to_string());
        }
        let value = args
            .next()
            .ok_or_else(|| format!("{flag} needs a value\n{}", usage()))?;
        let num = |v: &str| -> Result<f64, String> {
            v.parse::<f64>()
                .map_err(|_| format!("{flag}: '{v}' is not a number"))
        };
        match flag.as_str() {
            "--out" => out = value,
            "--controller" => {
                cfg.controller = ControllerKind::from_name(&value).map_err(|e| e.to_string())?
            }
            "--integrator" => {
                cfg.integrator = IntegratorKind::from_name(&value).map_err(|e| e.to_string())?
            }
            "--rtol" => cfg.rtol = num(&value)?,
            "--atol" => cfg.atol = num(&value)?,
            "--gamma" => cfg.gamma = num(&value)?,
            "--t-end" => cfg.t_end = num(&value)?,
            _ => return Err(format!("unknown flag {flag}\n{}", usage())),
        }
    }
    Ok((cfg, out))
}

fn main() -> ExitCode {
    let (cfg, out) = match parse() {
        Ok(x) => x,
        Err(msg) => {
            eprintln!("{msg}");
            return ExitCode::from(2);
        }
    };
    let start = std::time::Instant::now();
    let mut prepared = match cfg.prepare() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let (result, failure) = match prepared.run() {
        Ok(r) => (r, None),
        // failed part way: the samples up to the failure are still written
        Err(f) if !f.partial.is_empty() => (*f.partial, Some(f.error.to_string())),
        Err(f) => {
            eprintln!("error: {}", f.error);
            return ExitCode::FAILURE;
        }
    };
    let total = start.elapsed().as_secs_f64();
    if let Err(e) = result.save_mcap(&out) {
        eprintln!("error writing {out}: {e}");
        return ExitCode::FAILURE;
    }
    let sigma = match prepared.sigma_min() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    print!("{}", hfmc::summary(&result, sigma, total));
    println!("log: {out}");
    match failure {
        Some(msg) => {
            eprintln!("error: {msg}");
            ExitCode::FAILURE
        }
        None => ExitCode::SUCCESS,
    }
}
