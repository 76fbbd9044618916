//! The live link against the simulated hand: reading, falling back, surviving faults, recording.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use tactile_core::hand::recording::{Metadata, Recording};
use tactile_core::live::{
    BusConfig, BusReader, Faults, LinkEvent, LinkState, LinkStatus, Motion, Protocol, ReadMode,
    SimConfig, SimHand, TicksRecorder, record,
};

/// A motion whose every row is distinct, so that a sample can be matched to what was served.
fn ramp() -> Motion {
    Motion {
        rows: (0..300u16)
            .map(|i| {
                (
                    f64::from(i) * 0.01,
                    std::array::from_fn(|k| 1000 + i * 8 + k as u16),
                )
            })
            .collect(),
        looping: true,
    }
}

fn sim(dir: &Path, faults: Faults) -> SimHand {
    SimHand::start(SimConfig {
        link: dir.join("hand"),
        ids: std::array::from_fn(|k| 31 + k as u8),
        board_id: Some(30),
        protocol: Protocol::V1,
        motion: ramp(),
        faults,
    })
    .unwrap()
}

/// Events for `for_s` seconds.
fn collect(
    reader: &BusReader,
    for_s: f64,
) -> (Vec<tactile_core::live::BusSample>, Vec<LinkStatus>) {
    let until = Instant::now() + Duration::from_secs_f64(for_s);
    let (mut samples, mut statuses) = (Vec::new(), Vec::new());
    while Instant::now() < until {
        match reader.next_event(Duration::from_millis(50)) {
            Some(LinkEvent::Sample(s)) => samples.push(s),
            Some(LinkEvent::Status(s)) => statuses.push(s),
            None => {}
        }
    }
    (samples, statuses)
}

/// Every value is one its actuator reported (read one by one, or after a late answer, the
/// eight may come from different moments of the motion).
fn served(ticks: &[u32; 8]) -> bool {
    let rows = ramp().rows;
    (0..8).all(|k| rows.iter().any(|(_, r)| u32::from(r[k]) == ticks[k]))
}

fn link(dir: &Path) -> String {
    dir.join("hand").display().to_string()
}

#[test]
fn the_reader_sync_reads_the_simulated_hand_fast_and_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let _hand = sim(dir.path(), Faults::default());
    let reader = BusReader::start(BusConfig::rh8d(&link(dir.path())), None);
    let (samples, statuses) = collect(&reader, 2.0);
    assert!(
        statuses
            .iter()
            .any(|s| s.state == LinkState::Connected(ReadMode::Sync)),
        "{statuses:?}"
    );
    // At least 50 whole samples a second, after the first half second of connecting.
    let late: Vec<_> = samples.iter().filter(|s| s.time_s > 0.5).collect();
    let span = late.last().unwrap().time_s - late[0].time_s;
    let rate = (late.len() - 1) as f64 / span;
    assert!(rate >= 50.0, "{rate} samples a second");
    assert!(samples.iter().all(|s| served(&s.ticks)));
    assert!(samples.windows(2).all(|w| w[1].time_s > w[0].time_s));
    drop(reader);
}

#[test]
fn without_sync_read_it_reads_one_id_at_a_time() {
    let dir = tempfile::tempdir().unwrap();
    let _hand = sim(
        dir.path(),
        Faults {
            no_group_read: true,
            ..Faults::default()
        },
    );
    let reader = BusReader::start(BusConfig::rh8d(&link(dir.path())), None);
    let (samples, statuses) = collect(&reader, 1.5);
    assert!(
        statuses
            .iter()
            .any(|s| s.state == LinkState::Connected(ReadMode::OneByOne)),
        "{statuses:?}"
    );
    let late: Vec<_> = samples.iter().filter(|s| s.time_s > 0.5).collect();
    let rate = (late.len() - 1) as f64 / (late.last().unwrap().time_s - late[0].time_s);
    assert!(rate >= 50.0, "{rate} samples a second");
    assert!(samples.iter().all(|s| served(&s.ticks)));
}

#[test]
fn a_hand_that_falls_silent_is_reported_lost_and_read_again_when_it_answers() {
    let dir = tempfile::tempdir().unwrap();
    let _hand = sim(
        dir.path(),
        Faults {
            silent_from_s: Some(0.8),
            silent_for_s: Some(1.6),
            ..Faults::default()
        },
    );
    let reader = BusReader::start(BusConfig::rh8d(&link(dir.path())), None);
    let (samples, statuses) = collect(&reader, 4.0);
    let lost = statuses
        .iter()
        .position(|s| s.state == LinkState::Lost)
        .unwrap_or_else(|| panic!("never lost: {statuses:?}"));
    assert!(
        statuses[lost]
            .last_error
            .as_deref()
            .is_some_and(|e| e.contains("no answer")),
        "{:?}",
        statuses[lost]
    );
    assert!(
        statuses[lost..]
            .iter()
            .any(|s| matches!(s.state, LinkState::Connected(_))),
        "never reconnected: {statuses:?}"
    );
    // Samples before the silence and after it, none during it.
    assert!(samples.iter().any(|s| s.time_s < 0.8));
    assert!(samples.iter().any(|s| s.time_s > 2.5));
    assert!(!samples.iter().any(|s| (0.9..2.3).contains(&s.time_s)));
    assert!(samples.iter().all(|s| served(&s.ticks)));
}

#[test]
fn corrupt_answers_are_counted_and_never_become_values() {
    let dir = tempfile::tempdir().unwrap();
    let hand = sim(
        dir.path(),
        Faults {
            corrupt_every: Some(13),
            ..Faults::default()
        },
    );
    let reader = BusReader::start(BusConfig::rh8d(&link(dir.path())), None);
    let (samples, statuses) = collect(&reader, 2.0);
    let last = statuses.last().unwrap();
    assert!(last.errors > 0, "{last:?}");
    assert!(
        statuses.iter().any(|s| s
            .last_error
            .as_deref()
            .is_some_and(|e| e.contains("ID 3") && e.contains("corrupt"))),
        "{statuses:?}"
    );
    assert!(samples.len() > 30, "{} samples", samples.len());
    assert!(samples.iter().all(|s| served(&s.ticks)));
    assert!(
        hand.counters()
            .status_packets
            .load(std::sync::atomic::Ordering::Relaxed)
            > 0
    );
}

#[test]
fn a_missing_id_and_a_missing_port_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let _hand = sim(
        dir.path(),
        Faults {
            missing_id: Some(35),
            ..Faults::default()
        },
    );
    let reader = BusReader::start(BusConfig::rh8d(&link(dir.path())), None);
    let (samples, statuses) = collect(&reader, 1.0);
    assert!(samples.is_empty());
    let s = statuses.iter().find(|s| !s.missing_ids.is_empty()).unwrap();
    assert_eq!(s.missing_ids, vec![35]);
    assert!(s.last_error.as_deref().unwrap().contains("ID 35"), "{s:?}");

    let nowhere = dir.path().join("no-such-port").display().to_string();
    let reader = BusReader::start(BusConfig::rh8d(&nowhere), None);
    let (_, statuses) = collect(&reader, 0.5);
    let e = statuses.iter().find_map(|s| s.last_error.clone()).unwrap();
    assert!(
        e.contains("cannot open") && e.contains("no-such-port"),
        "{e}"
    );
    // Stopping waits for the thread to close the port, then returns.
    reader.stop();
}

fn metadata() -> Metadata {
    Recording::parse_csv(
        "# tactile-recording: 1\n# units: rad\n# hand: right\n# cloud: live\n# fingers: 5\ntime_s,31,32,33,34,35,36,37,38\n0,0,0,0,0,0,0,0,0\n",
        "m",
        None,
    )
    .unwrap()
    .metadata
}

#[test]
fn a_recording_is_valid_after_each_flush_and_finished_in_one_rename() {
    let dir = tempfile::tempdir().unwrap();
    let out: PathBuf = dir.path().join("live.csv");
    let mut rec = TicksRecorder::create(&out, metadata()).unwrap();
    let part = record::partial_path(&out);
    assert_eq!(rec.partial(), part);
    for i in 0..10u32 {
        rec.push(5.0 + f64::from(i) * 0.01, &[i, 1, 2, 3, 4, 5, 6, 4095])
            .unwrap();
    }
    let e = rec.push(5.0, &[0; 8]).unwrap_err().to_string();
    assert!(e.contains("does not increase"), "{e}");
    rec.flush().unwrap();
    // What a crash would leave: a readable recording in ticks, times from 0.
    let partial = Recording::load(&part).unwrap();
    assert_eq!(partial.samples.len(), 10);
    assert_eq!(
        partial.metadata.units,
        tactile_core::hand::ActuatorUnits::Ticks
    );
    assert_eq!(partial.samples[0].time_s, 0.0);
    assert_eq!(partial.samples[9].actuators[7], 4095.0);
    assert!(!out.exists());
    let done = rec.finish().unwrap();
    assert_eq!(done, out);
    assert!(!part.exists());
    assert_eq!(Recording::load(&out).unwrap(), partial);
    // Stopped before any sample: nothing is left behind.
    let empty = dir.path().join("empty.csv");
    let rec = TicksRecorder::create(&empty, metadata()).unwrap();
    assert!(rec.finish().unwrap_err().to_string().contains("no sample"));
    assert!(!empty.exists() && !record::partial_path(&empty).exists());
}

#[test]
fn an_unplugged_hand_is_reported_and_read_again_when_it_is_back() {
    let dir = tempfile::tempdir().unwrap();
    let hand = sim(dir.path(), Faults::default());
    let reader = BusReader::start(BusConfig::rh8d(&link(dir.path())), None);
    let (before, _) = collect(&reader, 1.0);
    assert!(!before.is_empty());
    // Unplugged: the device and its link go away.
    drop(hand);
    let (_, statuses) = collect(&reader, 1.5);
    assert!(
        statuses.iter().any(|s| s.state == LinkState::Lost),
        "{statuses:?}"
    );
    assert!(
        statuses.iter().any(|s| s
            .last_error
            .as_deref()
            .is_some_and(|e| e.contains("cannot open"))),
        "{statuses:?}"
    );
    // Plugged back in at the same path.
    let _hand = sim(dir.path(), Faults::default());
    let (after, statuses) = collect(&reader, 1.5);
    assert!(
        statuses
            .iter()
            .any(|s| matches!(s.state, LinkState::Connected(_))),
        "{statuses:?}"
    );
    assert!(after.len() > 20, "{} samples after replugging", after.len());
    assert!(after[0].time_s > before.last().unwrap().time_s);
}

#[test]
fn the_simulated_hand_answers_bulk_read_ping_and_read_as_protocol_1_0_says() {
    use std::io::{Read, Write};
    use tactile_core::live::packet::{self, BULK_READ, PING, READ};
    let dir = tempfile::tempdir().unwrap();
    let _hand = sim(dir.path(), Faults::default());
    let mut port = serialport::new(link(dir.path()), 1_000_000)
        .timeout(Duration::from_millis(200))
        .open()
        .unwrap();
    let mut ask = |bytes: Vec<u8>, answer_len: usize| -> Vec<u8> {
        port.write_all(&bytes).unwrap();
        let mut got = vec![0u8; answer_len];
        port.read_exact(&mut got).unwrap();
        got
    };
    // PING of the main board: an empty status packet.
    assert_eq!(
        ask(packet::instruction_bytes(30, PING, &[]), 6),
        packet::status_bytes(30, 0, &[])
    );
    // READ DATA of Present Position from ID 33: two bytes, little-endian.
    let got = ask(packet::instruction_bytes(33, READ, &[36, 2]), 8);
    assert_eq!(&got[..5], &[0xFF, 0xFF, 33, 4, 0]);
    assert_eq!(got[7], packet::checksum(&got[2..7]));
    let value = u16::from_le_bytes([got[5], got[6]]);
    assert!(ramp().rows.iter().any(|(_, r)| r[2] == value), "{value}");
    // BULK READ of 31 and 38: each answers in turn with its own status packet.
    let got = ask(
        packet::instruction_bytes(packet::BROADCAST_ID, BULK_READ, &[0, 2, 31, 36, 2, 38, 36]),
        16,
    );
    assert_eq!(&got[..5], &[0xFF, 0xFF, 31, 4, 0]);
    assert_eq!(&got[8..13], &[0xFF, 0xFF, 38, 4, 0]);
    let (a, b) = (
        u16::from_le_bytes([got[5], got[6]]),
        u16::from_le_bytes([got[13], got[14]]),
    );
    assert!(
        ramp().rows.iter().any(|(_, r)| r[0] == a && r[7] == b),
        "{a} {b}"
    );
}

#[test]
fn protocol_2_0_is_read_by_option() {
    let dir = tempfile::tempdir().unwrap();
    let _hand = SimHand::start(SimConfig {
        link: dir.path().join("hand"),
        ids: std::array::from_fn(|k| 31 + k as u8),
        board_id: Some(30),
        protocol: Protocol::V2,
        motion: ramp(),
        faults: Faults {
            corrupt_every: Some(17),
            ..Faults::default()
        },
    })
    .unwrap();
    let config = BusConfig {
        protocol: Protocol::V2,
        position: Protocol::V2.present_position(),
        ..BusConfig::rh8d(&link(dir.path()))
    };
    let reader = BusReader::start(config, None);
    let (samples, statuses) = collect(&reader, 1.5);
    assert!(
        statuses
            .iter()
            .any(|s| s.state == LinkState::Connected(ReadMode::Sync)),
        "{statuses:?}"
    );
    assert!(samples.len() > 50, "{} samples", samples.len());
    assert!(samples.iter().all(|s| served(&s.ticks)));
    assert!(
        statuses.last().unwrap().errors > 0,
        "corrupt packets counted"
    );
}
