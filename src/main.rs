//! The episcale binary: parse the command line, run, map errors to exit codes.

use clap::Parser;
use episcale::cli::{Cli, Cmd};
use episcale::commands;

fn main() {
    let cli = Cli::parse();
    let res = match &cli.cmd {
        Cmd::Build { targets, cfg, dry_run, force, jobs, executor, detach } => {
            commands::build_with(targets, cfg, *dry_run, *force, *jobs, *executor, *detach)
        }
        Cmd::Status { cfg } => commands::status(cfg),
        Cmd::ExecNode { cache, plan, tasks, index } => commands::exec_node(cache, plan, tasks, *index),
        Cmd::List { cfg } => commands::list(cfg),
        Cmd::Explain { target, cfg } => commands::explain(target, cfg),
        Cmd::Gc { cfg, dry_run, min_age } => commands::gc(cfg, *dry_run, std::time::Duration::from_secs(*min_age)),
        Cmd::Check { cfg, jobs, markdown } => commands::check(cfg, *jobs, *markdown),
        Cmd::ExecStage { key, cache } => commands::exec(key, cache),
        Cmd::Simulate(a) => commands::simulate(a),
        Cmd::Rdf { points, box_size, r_max, dr, r_excl, quantile, out } => {
            commands::standalone::rdf(points, *box_size, *r_max, *dr, *r_excl, *quantile, out)
        }
        Cmd::Sq { field, box_size, split, unresolved_bins, out } => {
            commands::standalone::sq(field, *box_size, *split, *unresolved_bins, out)
        }
        Cmd::Fttc { ux, uy, piv, spacing, pixel_size, young, poisson, lambda_fiji, tikhonov, out } => {
            commands::standalone::fttc(
                ux.as_deref(),
                uy.as_deref(),
                piv.as_deref(),
                *spacing,
                *pixel_size,
                *young,
                *poisson,
                lambda_fiji.map(|x| x * x).or(*tikhonov).unwrap_or(0.0),
                out,
            )
        }
        Cmd::Piv { frame_a, frame_b, window, overlap, passes, final_iterations, median_threshold, out } => {
            commands::standalone::piv(
                frame_a,
                frame_b,
                *window,
                *overlap,
                passes,
                *final_iterations,
                *median_threshold,
                out,
            )
        }
        Cmd::Bism { tx, ty, spacing, lambda, free_edges, out } => {
            commands::standalone::bism(tx, ty, *spacing, lambda, *free_edges, out)
        }
        Cmd::Wincorr { points, box_size, d, min_windows, out } => {
            commands::standalone::wincorr(points, *box_size, d, *min_windows, out)
        }
    };
    match res {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("episcale: {e:#}");
            std::process::exit(2);
        }
    }
}
