//! `swinglab rig serve PROFILE [--listen ADDR] [--token-file F] [--speed X] [--arrays FORM]
//! [--fault SPEC]...`:
//! the simulated rig of a profile as a network rig ([`crate::rig::server`], protocol in
//! `docs/rig-protocol.md`).
//!
//! The first line on stdout is `listening tcp://HOST:PORT` (with the chosen port for
//! `--listen 127.0.0.1:0`), for scripts and tests; connections and motions are logged on stderr.
//! It runs until killed (Ctrl-C). Exit status 1 when it cannot start (bad profile, address,
//! token file, option).
//!
//! `--live [ADDR]` serves what the rig sends to Foxglove while it runs (`/rig/samples` and
//! `/rig/result` as a console records them, the other frames as `/event` lines, all on the
//! rig's clock): the robot's side of a session, watched without the console. The live server
//! advertises every topic of a recording, as the console's does; the other topics stay empty.

use crate::rig::fault::Fault;
use crate::rig::server::{ServeOptions, Server};
use crate::rig::sim::{SimRig, SimTiming};
use crate::session::LoadedProfile;
use clap::{Args, Subcommand};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

#[derive(Subcommand, Debug)]
pub enum RigCommand {
    /// Serve a profile's simulated rig over TCP (the reference rig for labs and tests).
    Serve(ServeArgs),
}

#[derive(Args, Debug)]
pub struct ServeArgs {
    /// The profile whose rig to simulate: `bats/NAME`, `pitchers/NAME` or a path.
    pub profile: String,
    /// Address to listen on. Loopback by default; any other address requires --token-file.
    #[arg(long, value_name = "HOST:PORT", default_value = "127.0.0.1:7070")]
    pub listen: String,
    /// File holding the shared secret the console must send in its hello
    /// (`swinglab --rig … --token-file FILE`).
    #[arg(long, value_name = "FILE")]
    pub token_file: Option<PathBuf>,
    /// Run modelled time this many times faster than real time (tests: 1000). The swing cycle
    /// is the profile's `[rig] swing_duration_s` (default 3 s).
    #[arg(
        long,
        value_name = "X",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub speed: f64,
    /// How sample arrays are sent: `f64le` (base64 of little-endian doubles: exact, about half
    /// the size, fast to read) or `json` (arrays of numbers, for reading the traffic).
    #[arg(long, value_name = "FORM", default_value = "f64le")]
    pub arrays: crate::rig::arrays::ArrayEncoding,
    /// Inject a fault (repeatable): drop-after=N, drop-mid=N, kill-mid=N, delay=SECONDS,
    /// nan-samples, nan-result=N, garbage, oversized.
    #[arg(long, value_name = "SPEC")]
    pub fault: Vec<String>,
    /// Serve the rig's frames (samples, results, state changes) live to Foxglove.
    #[command(flatten)]
    pub live: crate::live::LiveArgs,
}

pub fn run(c: RigCommand) -> anyhow::Result<ExitCode> {
    match c {
        RigCommand::Serve(a) => serve(a),
    }
}

fn serve(a: ServeArgs) -> anyhow::Result<ExitCode> {
    let faults = a
        .fault
        .iter()
        .map(|s| s.parse::<Fault>())
        .collect::<Result<Vec<_>, _>>()
        .map_err(anyhow::Error::msg)?;
    let token = match &a.token_file {
        Some(p) => Some(crate::rig::client::read_token(p).map_err(anyhow::Error::msg)?),
        None => None,
    };
    // a name found in the build tree is said, as `bat modes` and `pitch solve` say it
    if let Ok(f) = crate::profile::find(&a.profile, "bats")
        .or_else(|_| crate::profile::find(&a.profile, "pitchers"))
        && f.path.is_file()
        && let Some(note) = f.note(&a.profile)
    {
        errln!("rig serve: note: {note}");
    }
    let rig = match crate::session::files::load_profile(&a.profile).map_err(anyhow::Error::msg)? {
        // the swing cycle is the profile's `[rig] swing_duration_s`
        LoadedProfile::Bat(p) => {
            SimRig::hitter(&p, SimTiming::of(&p)).map_err(anyhow::Error::msg)?
        }
        LoadedProfile::Pitcher(p) => SimRig::pitcher(p),
    };
    let hello = rig.hello();
    // before the rig listens: a bad address or a busy port is a plain error
    let live = match a.live.options().map_err(anyhow::Error::msg)? {
        Some(o) => Some(crate::live::start(&o).map_err(anyhow::Error::msg)?),
        None => None,
    };
    let (observe, live): (Option<crate::rig::server::Observer>, _) = match live {
        Some((publisher, handle)) => {
            for line in handle.banner() {
                errln!("rig serve: {line}");
            }
            let observe = move |f: &crate::rig::protocol::FromRig, clock_s: f64| {
                publisher.send(crate::session::encode::rig_frame(f, clock_s));
            };
            (Some(Arc::new(observe)), Some(handle))
        }
        None => (None, None),
    };
    let server = Server::bind(
        rig,
        ServeOptions {
            listen: a.listen.clone(),
            token,
            speed: a.speed,
            faults: faults.clone(),
            log: Arc::new(|l: &str| errln!("rig serve: {l}")),
            observe,
            arrays: a.arrays,
        },
    )
    .map_err(anyhow::Error::msg)?;
    {
        let mut out = std::io::stdout().lock();
        writeln!(out, "listening tcp://{}", server.local_addr())?;
        out.flush()?;
    }
    errln!(
        "rig serve: `{}` ({}, {} Hz, heartbeat {} s), speed ×{}, arrays {}{}{}",
        hello.name,
        hello.kind.name(),
        hello.sensor_rate_hz,
        hello.heartbeat_period_s,
        a.speed,
        a.arrays.name(),
        if a.token_file.is_some() {
            ", token required"
        } else {
            ""
        },
        if faults.is_empty() {
            String::new()
        } else {
            format!(", faults: {}", a.fault.join(" "))
        }
    );
    let served = server.run().map_err(anyhow::Error::msg);
    if let Some(h) = &live {
        h.finish(std::time::Duration::ZERO);
    }
    served?;
    Ok(ExitCode::SUCCESS)
}
