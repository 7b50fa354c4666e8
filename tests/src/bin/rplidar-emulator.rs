//! `rplidar-emulator`: the pty RPLIDAR S2 emulator as a process, for the Python peer tests
//! (Slamtec's SDK through `pyrplidarsdk` opens the printed port like a real device).
//!
//! Prints the pty slave path on the first stdout line, then serves until stdin closes.
//! Options: `--typical ID` (default 1, DenseBoost), `--garbage-at K` (inject garbage before
//! capsule K; repeatable), `--garbage-every N` (garbage before every capsule K with
//! K mod N = N/2, so every turn of N capsules is damaged the same way).

use agrinav_tests::rplidar_emulator::{Emulator, EmulatorConfig, Fault};
use std::io::{Read, Write};

fn main() {
    let mut cfg = EmulatorConfig::default();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i < args.len() {
        let value = args.get(i + 1).and_then(|v| v.parse::<usize>().ok());
        match (args[i].as_str(), value) {
            ("--typical", Some(v)) => cfg.typical = v as u16,
            ("--garbage-at", Some(v)) => {
                cfg.faults.push((v, Fault::Garbage(vec![0x13, 0x37, 0x42])))
            }
            ("--garbage-every", Some(n)) if n > 0 => {
                let every = (n / 2..cfg.max_units).step_by(n);
                cfg.faults
                    .extend(every.map(|k| (k, Fault::Garbage(vec![0x13, 0x37, 0x42]))));
            }
            _ => {
                eprintln!(
                    "usage: rplidar-emulator [--typical ID] [--garbage-at K]... [--garbage-every N]"
                );
                std::process::exit(2);
            }
        }
        i += 2;
    }
    let emu = Emulator::spawn(cfg);
    println!("{}", emu.path);
    let _ = std::io::stdout().flush();
    let mut sink = Vec::new();
    let _ = std::io::stdin().read_to_end(&mut sink);
}
