//! Event logs against real peers: PyPI lcm's `EventLog` reads what our liblcm-backed writer
//! writes and writes what our pure-Rust reader reads; `lcm-logger` (Debian liblcm-bin) records
//! Python-published scans on udpm inside a private network namespace and we decode the log.

use agrinav_bridge::lcm::{Event, EventLogReader, EventLogWriter};
use agrinav_lcm_types::lcm::{LcmType, bot_core::planar_lidar_t};
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace")
        .to_path_buf()
}

fn python() -> PathBuf {
    let py = std::env::var_os("AGRINAV_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join(".venv/bin/python"));
    assert!(
        py.exists(),
        "{} missing: create the venv (scripts/test.sh does)",
        py.display()
    );
    py
}

fn peer() -> PathBuf {
    root().join("bridge/tests/peer/eventlog_peer.py")
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("eventlog-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch");
    d
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?}: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf8")
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn expected() -> Vec<(i64, String, Vec<u8>)> {
    vec![
        (1_000_000, "RAW".into(), (4..16).collect()),
        (2_000_000, "LIDAR".into(), vec![]),
        (3_500_000, "X".repeat(63), vec![0xff; 300]),
    ]
}

#[test]
fn python_reads_what_we_write() {
    let p = scratch("py-reads").join("ours.lcmlog");
    {
        let mut w = EventLogWriter::create(&p).unwrap();
        for (ts, ch, data) in expected() {
            w.write(ts, &ch, &data).unwrap();
        }
    }
    let json: serde_json::Value =
        serde_json::from_str(&run(Command::new(python()).arg(peer()).arg("dump").arg(&p))).unwrap();
    let evs = json.as_array().unwrap();
    assert_eq!(evs.len(), 3);
    for (i, (ev, (ts, ch, data))) in evs.iter().zip(expected()).enumerate() {
        assert_eq!(ev["eventnum"], i as i64);
        assert_eq!(ev["timestamp"], ts);
        assert_eq!(ev["channel"], ch.as_str());
        assert_eq!(ev["data"], hex(&data).as_str());
    }
}

#[test]
fn we_read_what_python_writes_and_report_its_cut_tail() {
    let p = scratch("we-read").join("py.lcmlog");
    run(Command::new(python()).arg(peer()).arg("write").arg(&p));
    let evs: Vec<Event> = EventLogReader::open(&p)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let got: Vec<_> = evs
        .iter()
        .map(|e| (e.timestamp_us, e.channel.clone(), e.data.clone()))
        .collect();
    assert_eq!(got, expected());
    assert_eq!(
        evs.iter().map(|e| e.event_number).collect::<Vec<_>>(),
        vec![0, 1, 2]
    );
    // Cut the file inside the last record: two good events, then a Truncated error.
    let bytes = std::fs::read(&p).unwrap();
    let items: Vec<_> = EventLogReader::new(&bytes[..bytes.len() - 100]).collect();
    assert_eq!(items.len(), 3);
    assert!(items[..2].iter().all(Result::is_ok));
    assert!(
        matches!(
            items[2],
            Err(agrinav_bridge::lcm::EventLogError::Truncated { .. })
        ),
        "{:?}",
        items[2]
    );
}

#[test]
fn lcm_logger_records_udpm_scans_that_we_decode() {
    let dir = scratch("logger");
    let types = dir.join("py");
    std::fs::create_dir_all(&types).unwrap();
    run(Command::new("lcm-gen")
        .arg("-p")
        .arg("--ppath")
        .arg(&types)
        .arg(root().join("lcm-types/lcm/bot_core_planar_lidar_t.lcm")));
    let log = dir.join("session.lcmlog");
    let url = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";
    // Everything on udpm runs inside a private network namespace with only lo.
    let script = format!(
        "set -e; ip link set lo up; ip route add 224.0.0.0/4 dev lo; \
         lcm-logger --lcm-url='{url}' -f '{log}' & LOGGER=$!; sleep 0.5; \
         '{py}' '{peer}' publish-scans '{url}' '{types}' 5; sleep 0.5; \
         kill -INT $LOGGER; wait $LOGGER || true",
        log = log.display(),
        py = python().display(),
        peer = peer().display(),
        types = types.display(),
    );
    run(Command::new("unshare").args(["-n", "bash", "-c", &script]));
    let evs: Vec<Event> = EventLogReader::open(&log)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(evs.len(), 5, "lcm-logger recorded {} events", evs.len());
    for (i, ev) in evs.iter().enumerate() {
        assert_eq!(ev.channel, "LIDAR");
        assert_eq!(ev.event_number, i as i64);
        let scan = planar_lidar_t::decode(&ev.data).expect("decodes");
        assert_eq!(scan.utime, 1_700_000_000_000_000 + i as i64);
        assert_eq!(scan.ranges.len(), 1081);
        assert_eq!(scan.ranges[3], 1.003);
    }
}
