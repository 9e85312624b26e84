//! `analysis run`: one run, its measures printed (a table, or one JSON line).

use crate::cli::RunArgs;
use crate::config_file::load_config_single;
use crate::error::CliError;
use kernel::trace::NoTrace;
use kernel::{Config, RunOptions};
use std::time::Instant;

/// One run as `run` and `trace` make it: the config loaded and validated,
/// the policy and seed from the arguments, the trace sent to `sink`.
pub fn run_one(
    args: &RunArgs,
    sink: &mut dyn kernel::trace::TraceSink,
) -> Result<(Config, kernel::RunResult), CliError> {
    let cfg = load_config_single(&args.config, &args.set)?;
    let opts = RunOptions {
        check_invariants: args.check_invariants,
        integrator: args.integrator.resolve_for([&cfg])?,
        ..RunOptions::default()
    };
    let res = kernel::run_policy(&cfg, args.policy, args.seed, sink, opts)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    Ok((cfg, res))
}

/// The `run` command.
pub fn command(args: &RunArgs, json: bool) -> Result<(), CliError> {
    let start = Instant::now();
    let (cfg, res) = run_one(args, &mut NoTrace)?;
    let wall = start.elapsed().as_secs_f64();
    let s = &res.summary;
    if let Some(field) = crate::report::summary_non_finite(s) {
        return Err(CliError::Failed(format!("{field} is not a finite number")));
    }
    if json {
        let mut obj = serde_json::to_value(s).expect("summary serialises");
        let map = obj.as_object_mut().expect("summary is an object");
        map.insert("policy".into(), args.policy.name().into());
        map.insert("seed".into(), args.seed.into());
        map.insert("config_hash".into(), cfg.hash().into());
        map.insert("stale_events".into(), res.stale_events.into());
        map.insert(
            "diagnostics".into(),
            serde_json::to_value(&res.diagnostics).expect("diagnostics serialise"),
        );
        map.insert("wall_s".into(), wall.into());
        map.insert(
            "manifest".into(),
            serde_json::to_value(crate::report::build_manifest()).expect("serialises"),
        );
        println!("{obj}");
    } else {
        println!("config          {}", args.config.display());
        println!("policy          {}", args.policy);
        println!("seed            {}", args.seed);
        println!("V_f             {:.4}", s.v_f);
        println!("E_e             {:.2} %", 100.0 * s.e_e);
        println!("m_v             {:.4}", s.m_v);
        println!("food delivered  {}", s.food_delivered);
        println!("avoidances      {}", s.avoidances);
        println!("final F         {:.4}", s.final_f);
        let d = &res.diagnostics;
        println!(
            "trips           {} ({:.1} % delivered, mean {:.1} s)",
            d.trips,
            100.0 * d.success(),
            d.mean_trip()
        );
        println!(
            "time shares     Wait {:.1} %, rotating {:.1} % of moving time",
            100.0 * d.wait_share(),
            100.0 * d.rotating_share()
        );
        println!(
            "avoidances at   nest {}, rim band {}, outside {}",
            d.avoid_in_nest, d.avoid_rim, d.avoid_outside
        );
        println!(
            "events          {} (+{} stale predictions)",
            s.events, res.stale_events
        );
        println!("wall time       {:.3} ms", wall * 1e3);
    }
    Ok(())
}
