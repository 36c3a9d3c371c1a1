//! The episcale binary: parse the command line, run, map errors to exit codes.

use clap::Parser;
use episcale::cli::{Cli, Cmd};
use episcale::commands;

fn main() {
    let cli = Cli::parse();
    // the environment is read here, at the edge, and handed to the stages
    episcale::stages::simulate::set_ignore_memory(std::env::var_os("EPISCALE_IGNORE_MEMORY").is_some());
    let res = match &cli.cmd {
        Cmd::Build(a) => commands::build(a),
        Cmd::Status { cfg } => commands::status(cfg),
        Cmd::ExecNode { cache, plan, tasks, index } => commands::exec_node(cache, plan, tasks, *index),
        Cmd::List { cfg } => commands::list(cfg),
        Cmd::Explain { target, cfg } => commands::explain(target, cfg),
        Cmd::Gc { cfg, dry_run, min_age } => commands::gc(cfg, *dry_run, std::time::Duration::from_secs(*min_age)),
        Cmd::Check { cfg, jobs, markdown, claims, against } => {
            commands::check(cfg, *jobs, *markdown, claims, against.as_deref())
        }
        Cmd::Arrest { cfg, panels } => commands::arrest::arrest(cfg, panels),
        Cmd::Decide { cfg, jobs, budget, dry_run, executor } => {
            commands::decide::decide(cfg, *jobs, *budget, *dry_run, *executor)
        }
        Cmd::Relaxation { cfg, jobs, dry_run } => commands::relaxation::relaxation(cfg, *jobs, *dry_run),
        Cmd::Bracket { cfg, jobs, dry_run, panel } => {
            commands::bracket::bracket(cfg, *jobs, *dry_run, panel.as_deref())
        }
        Cmd::Readme { path, figures, config, check } => commands::readme::readme(path, figures, config, *check),
        Cmd::Report { cfg, jobs, check: false } => commands::report::report(cfg, *jobs),
        Cmd::Report { cfg, check: true, .. } => commands::report::check(cfg),
        Cmd::Dag { cfg, target, format } => commands::report::dag(cfg, target, format),
        Cmd::ExecStage { key, cache } => commands::exec(key, cache),
        Cmd::Simulate(a) => commands::simulate(a),
        Cmd::Rdf(a) => commands::standalone::rdf(a),
        Cmd::Sq(a) => commands::standalone::sq(a),
        Cmd::Fttc(a) => commands::standalone::fttc(a),
        Cmd::Piv(a) => commands::standalone::piv(a),
        Cmd::Bism(a) => commands::standalone::bism(a),
        Cmd::Wincorr(a) => commands::standalone::wincorr(a),
    };
    match res {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("episcale: {e:#}");
            std::process::exit(2);
        }
    }
}
