//! `supervisor replay <verb> FILE`: tools on recorded MCAP logs. The logic lives in
//! `runlog::replay`; this is arguments, printing and exit codes (1 = the file is bad or
//! the check failed, 2 = bad usage).

use super::Failure;
use clap::{Args, Subcommand};
use runlog::replay::{self, ReplayError};
use std::path::PathBuf;

#[derive(Args)]
pub struct ReplayArgs {
    #[command(subcommand)]
    pub verb: Verb,
}

#[derive(Subcommand)]
pub enum Verb {
    /// Duration, topics with message counts and rates, schemas, drops, config, events.
    Info {
        /// The log.
        file: PathBuf,
        /// Print one JSON object instead of the report.
        #[arg(long)]
        json: bool,
    },
    /// One CSV per topic, columns named after the message fields.
    Export {
        /// The log.
        file: PathBuf,
        /// Output directory (created if needed).
        #[arg(long, value_name = "DIR")]
        csv: PathBuf,
    },
    /// Paper-style figures: trajectory, error components, torques, observer estimates.
    Plot {
        /// The log.
        file: PathBuf,
        /// Output directory (created if needed).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
    /// Republish the recorded bus messages onto live iceoryx2 topics, paced by their log times,
    /// under the namespace NS (iceoryx2 prefix `NS_`, root `$TMPDIR/wmr-replay/NS/iox`); with
    /// --live, also stream every recorded channel to the Foxglove app, which can pause, seek and
    /// change the speed.
    Play {
        /// The log.
        file: PathBuf,
        /// Speed factor (2 = twice as fast as recorded).
        #[arg(long, default_value_t = 1.0, value_name = "X")]
        rate: f64,
        /// Start over at the end, until interrupted (Ctrl-C).
        #[arg(long = "loop")]
        looped: bool,
        /// Only these topics, comma-separated (e.g. plant/state,inner/torque).
        #[arg(long, value_delimiter = ',', value_name = "A,B")]
        topics: Vec<String>,
        /// Skip the first S seconds of the log.
        #[arg(long, value_name = "S")]
        start: Option<f64>,
        /// Stop S seconds after the log's first message.
        #[arg(long, value_name = "S")]
        end: Option<f64>,
        /// iceoryx2 namespace of the republished topics.
        #[arg(long, default_value = "replay", value_name = "NS")]
        namespace: String,
        /// Also stream every recorded channel (bus, /tf, /robot/pose, /reference/pose, /scene,
        /// /supervisor/events; or those of --topics) over the Foxglove WebSocket protocol on
        /// ADDR (default 127.0.0.1:8765; port 0 picks a free one); the address is printed. The
        /// app's play/pause, speed and seek control the player; at the end it waits (the app can
        /// seek back) until Ctrl-C, unless --loop.
        #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = runlog::live::DEFAULT_ADDR)]
        live: Option<String>,
    },
    /// Recorded controller inputs through the current controllers; exit 0 only if every output
    /// is identical bit for bit, else print the first divergence and exit 1.
    Resim {
        /// The log.
        file: PathBuf,
    },
    /// Rewrite a crashed or truncated log into a valid one.
    Recover {
        /// The damaged log.
        file: PathBuf,
        /// The valid log to write.
        out: PathBuf,
    },
}

fn fail(e: ReplayError) -> Failure {
    Failure::Run(e.to_string())
}

/// Runs `supervisor replay`.
pub fn run(a: &ReplayArgs) -> Result<(), Failure> {
    match &a.verb {
        Verb::Info { file, json } => {
            let info = replay::info::info(file).map_err(fail)?;
            if *json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&info).map_err(|e| Failure::Run(e.to_string()))?
                );
            } else {
                print!("{}", info.text());
            }
            match &info.problem {
                Some(p) => Err(Failure::Run(format!(
                    "{p} (the report above covers the readable part; `supervisor replay recover` \
                     rewrites it into a valid file)"
                ))),
                None => Ok(()),
            }
        }
        Verb::Export { file, csv } => {
            let ex = replay::export::export_csv(file, csv).map_err(fail)?;
            for (topic, path, rows) in &ex.files {
                println!("{topic}: {rows} rows -> {}", path.display());
            }
            println!("{} messages exported", ex.messages);
            ex.problem.map_or(Ok(()), |p| Err(Failure::Run(p)))
        }
        Verb::Plot { file, out } => {
            for p in replay::plot::plot(file, out).map_err(fail)? {
                println!("{}", p.display());
            }
            Ok(())
        }
        Verb::Play {
            file,
            rate,
            looped,
            topics,
            start,
            end,
            namespace,
            live,
        } => {
            let live = super::live_addr(live.as_deref())?;
            let o = supervisor::play::PlayOptions {
                rate: *rate,
                looped: *looped,
                topics: topics.clone(),
                start_s: *start,
                end_s: *end,
                namespace: namespace.clone(),
                live,
            };
            supervisor::play::validate(&o).map_err(|e| Failure::Usage(e.to_string()))?;
            let p = supervisor::play::play(file, &o, super::print_live).map_err(|e| match e {
                ReplayError::Live(l) => Failure::Usage(l.to_string()),
                other => fail(other),
            })?;
            println!(
                "played {} messages ({} pass{}, {:.3} s of log each) under iceoryx2 prefix {} (root {}){}{}",
                p.messages,
                p.passes,
                if p.passes == 1 { "" } else { "es" },
                p.span_s,
                p.prefix,
                p.root.display(),
                p.live
                    .map(|a| format!(" and live on ws://{a}"))
                    .unwrap_or_default(),
                if p.interrupted { "; interrupted" } else { "" }
            );
            Ok(())
        }
        Verb::Resim { file } => {
            let r = replay::resim::resim(file).map_err(fail)?;
            println!(
                "resim: {} outer steps, {} inner steps, {} output fields compared, {} recorded \
                 controller restarts reproduced",
                r.outer_steps, r.inner_steps, r.fields_compared, r.restarts
            );
            match &r.first {
                None => {
                    println!("identical: every recorded output matches the current controllers bit for bit");
                    Ok(())
                }
                Some(d) => {
                    let fields: Vec<String> = r
                        .divergent_fields
                        .iter()
                        .map(|(f, n)| format!("{f} ×{n}"))
                        .collect();
                    println!("differing values: {}", fields.join(", "));
                    Err(Failure::Run(format!(
                        "resim: {} output messages differ; first divergence: {d}",
                        r.divergent_messages
                    )))
                }
            }
        }
        Verb::Recover { file, out } => {
            let r = replay::recover::recover(file, out).map_err(fail)?;
            match &r.problem {
                Some(p) => println!("input: {p}"),
                None => println!("input was complete"),
            }
            println!(
                "recovered {} messages into {} (valid, with summary and index)",
                r.messages,
                out.display()
            );
            Ok(())
        }
    }
}
