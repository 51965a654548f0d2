//! `host [train]`: one run, or a seed group (`--seeds`, or `--resume` of a
//! group's directory), from arguments to the closing report.

use std::process::ExitCode;

use super::args::TrainArgs;
use super::interrupt::install_interrupt_handler;
use super::prepare::{prepare_fresh, prepare_resume};
use super::request::TrainRequest;
use super::resume::guard;
use super::trainer::{self, Outcome};

pub fn run_train(args: TrainArgs) -> anyhow::Result<ExitCode> {
    if args.seeds.is_some()
        || args
            .resume
            .as_deref()
            .is_some_and(super::group::cli::is_group_dir)
    {
        // A group's seeds write as a single run does: a full disk gets the
        // same hint (`--resume <out>` continues the whole group).
        let dir = args.resume.clone().or_else(|| args.out.clone());
        return super::group::cli::run_group(args).map_err(|e| match &dir {
            Some(dir) => guard::full_disk_hint(e, dir),
            None => e,
        });
    }
    let run = match &args.resume {
        Some(dir) => match prepare_resume(&args, dir)? {
            Some(run) => run,
            None => return Ok(ExitCode::SUCCESS),
        },
        None => prepare_fresh(&args)?,
    };
    // SAFETY: nothing else runs yet: no workers, no pool, no tensor work.
    unsafe { super::device::set_threads(run.cfg.threads) };
    install_interrupt_handler();
    let result = trainer::train(TrainRequest {
        config: run.cfg.clone(),
        objective: &run.plugin,
        info: run.plugin.info(),
        run_dir: run.run_dir.clone(),
        quiet: args.quiet,
        resume: run.resume,
        bench: None,
    })
    .map_err(|e| guard::full_disk_hint(e, &run.run_dir))?;
    match result.outcome {
        Outcome::Interrupted => Ok(ExitCode::from(130)),
        Outcome::Completed => {
            println!("{}", result.done_line(&run.run_dir));
            Ok(ExitCode::SUCCESS)
        }
    }
}
