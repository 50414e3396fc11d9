//! Round trips and bad input for the log format: what the writer writes the reader gives back,
//! and nothing a file or a body holds makes either panic.

use super::error::LogError;
use super::layout::{Logged, MsgHeader, Topic, FORMAT_VERSION, PROFILE, RAW_ENCODING};
use super::reader::LogReader;
use super::writer::{Job, LogCompression, LogWriter, RecordOptions, RunInfo};
use crate::ipc::control::{Command, EnvStatus};
use crate::messages::{EpisodeEnd, FalseTargetMarks, PlannerOverride, PolicyStats};
use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use std::path::PathBuf;
use th_types::{ActionMsg, GtFrame, LongTermGoal, MapView, Observation, Segmentation, StageReport};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("th_rec_{}_{name}", std::process::id()));
    let _ = std::fs::remove_file(&d);
    d
}

fn info() -> RunInfo {
    RunInfo {
        format: FORMAT_VERSION,
        build: "test".into(),
        mode: "lockstep".into(),
        step_period_ms: 100.0,
        config: String::new(),
        episodes: vec![0],
        streams: Topic::ALL.iter().map(|t| t.key().to_string()).collect(),
        compression: LogCompression::Zstd,
        map_image_every: 1,
        subsample: 1,
    }
}

fn obs(step: u32) -> Box<Observation> {
    let mut o = Observation::new_boxed();
    o.set_size(8, 4).unwrap();
    o.step = step;
    o.episode = 3;
    for (i, p) in o.rgb[..96].iter_mut().enumerate() {
        *p = (i as u32 * 7 + step) as u8;
    }
    for (i, d) in o.depth[..32].iter_mut().enumerate() {
        *d = i as f32 * 0.25;
    }
    o
}

fn job<T: Logged>(w: &LogWriter, topic: Topic, step: u32, v: &T) -> Job {
    let mut data = w.buffer();
    MsgHeader {
        episode: 3,
        step,
        stage: 0,
        flags: 0,
    }
    .write(&mut data);
    v.encode(&mut data);
    Job {
        topic,
        log_time: 1000 + step as u64,
        publish_time: 1000 + step as u64,
        data,
    }
}

fn write_log(path: &PathBuf, steps: u32, compression: LogCompression) {
    let mut o = RecordOptions::new(path);
    o.compression = compression;
    o.overwrite = true;
    let mut w = LogWriter::start(&o, &info(), true).unwrap();
    let mut map = MapView::new_boxed();
    map.size = 16;
    map.cells[..256]
        .iter_mut()
        .enumerate()
        .for_each(|(i, c)| *c = i as u32 % 5);
    for s in 0..steps {
        let j = job(&w, Topic::Obs, s, &*obs(s));
        w.submit(j);
        let j = job(&w, Topic::Map, s, &*map);
        w.submit(j);
        let a = ActionMsg {
            episode: 3,
            step: s,
            action: 1,
            ..Default::default()
        };
        let j = job(&w, Topic::Action, s, &a);
        w.submit(j);
    }
    let s = w.finish().unwrap();
    assert_eq!(s.messages.get("/camera/rgb"), Some(&(steps as u64)));
    assert_eq!(s.messages.get("/map/semantic"), Some(&(steps as u64)));
}

#[test]
fn what_is_written_reads_back_with_every_compression() {
    for c in [LogCompression::Zstd, LogCompression::Lz4, LogCompression::None] {
        let p = tmp(&format!("rt_{c:?}"));
        write_log(&p, 5, c);
        let mut r = LogReader::open(&p).unwrap();
        assert_eq!(r.info, info());
        let mut seen = BTreeMap::new();
        while let Some(m) = r.next_msg().unwrap() {
            *seen.entry(m.topic).or_insert(0) += 1;
            if m.topic == Topic::Obs {
                assert!(m.complete);
                let mut back = Observation::new_boxed();
                back.decode(&m.body).unwrap();
                let want = obs(m.header.step);
                assert_eq!(back.rgb_slice(), want.rgb_slice());
                assert_eq!(back.depth_slice(), want.depth_slice());
                assert_eq!(back.camera.width, 8);
            }
        }
        assert!(r.truncated.is_none(), "{c:?}");
        assert_eq!(seen.get(&Topic::Obs), Some(&5));
        assert_eq!(seen.get(&Topic::Action), Some(&5));
        assert_eq!(seen.get(&Topic::MapImage), Some(&5));
        let _ = std::fs::remove_file(&p);
    }
}

#[test]
fn a_file_cut_anywhere_reads_to_its_last_complete_chunk_without_panicking() {
    let p = tmp("cut");
    let mut o = RecordOptions::new(&p);
    o.overwrite = true;
    o.chunk_mib = 1;
    let mut w = LogWriter::start(&o, &info(), true).unwrap();
    for s in 0..40 {
        let mut big = Observation::new_boxed();
        big.set_size(640, 480).unwrap();
        big.rgb
            .iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v = (i * 31 + s) as u8);
        let j = job(&w, Topic::Obs, s as u32, &*big);
        w.submit(j);
    }
    w.finish().unwrap();
    let bytes = std::fs::read(&p).unwrap();
    let cut = tmp("cut_part");
    let mut best = 0;
    for k in 1..=12 {
        let n = bytes.len() * k / 13;
        std::fs::write(&cut, &bytes[..n]).unwrap();
        match LogReader::open(&cut) {
            Ok(mut r) => {
                let mut count = 0;
                loop {
                    match r.next_msg() {
                        Ok(Some(_)) => count += 1,
                        Ok(None) => break,
                        Err(e) => panic!("a cut file must read as truncated, got {e}"),
                    }
                }
                assert!(r.truncated.is_some(), "cut at {n} of {} bytes", bytes.len());
                assert!(count >= best, "later cuts read at least as much");
                best = count;
            }
            Err(e) => assert!(
                n < 4096,
                "only a cut inside the first chunk may fail to open: {e}"
            ),
        }
    }
    assert!(best > 10, "most of the file is read back ({best} of 40)");
    let _ = std::fs::remove_file(&p);
    let _ = std::fs::remove_file(&cut);
}

fn raw_mcap(path: &PathBuf, first_topic: &str, info_json: &[u8], obs_schema: &str) {
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new().profile(PROFILE).create(f).unwrap();
    let s = w.add_schema("th.RunInfo.v1", "jsonschema", b"{}").unwrap();
    let c = w.add_channel(s, first_topic, "json", &BTreeMap::new()).unwrap();
    let h = |channel_id| mcap::records::MessageHeader {
        channel_id,
        sequence: 1,
        log_time: 1,
        publish_time: 1,
    };
    w.write_to_known_channel(&h(c), info_json).unwrap();
    let s2 = w.add_schema(obs_schema, RAW_ENCODING, b"").unwrap();
    let c2 = w
        .add_channel(s2, Topic::Obs.topic(), RAW_ENCODING, &BTreeMap::new())
        .unwrap();
    w.write_to_known_channel(&h(c2), &[0u8; 16]).unwrap();
    w.finish().unwrap();
}

#[test]
fn foreign_files_and_other_versions_are_refused_with_a_reason() {
    let p = tmp("notmcap");
    std::fs::write(&p, b"hello, this is not a recording").unwrap();
    assert!(matches!(LogReader::open(&p), Err(LogError::Foreign { .. })));

    let info_json = serde_json::to_vec(&info()).unwrap();
    raw_mcap(&p, "/camera/image_raw", &info_json, "th::Observation.v1");
    let e = LogReader::open(&p).err().expect("foreign MCAP refused");
    assert!(e.to_string().contains("/camera/image_raw"), "{e}");

    let mut old = info();
    old.format = 99;
    raw_mcap(
        &p,
        "/th/run",
        &serde_json::to_vec(&old).unwrap(),
        "th::Observation.v1",
    );
    let e = LogReader::open(&p).err().expect("other format refused");
    assert!(matches!(e, LogError::Version { .. }), "{e}");

    raw_mcap(&p, "/th/run", &info_json, "th::Observation.v0");
    let mut r = LogReader::open(&p).unwrap();
    let e = r.next_msg().expect_err("other payload version refused");
    let text = e.to_string();
    assert!(
        text.contains("th::Observation.v0") && text.contains("th::Observation.v1"),
        "{text}"
    );
    let _ = std::fs::remove_file(&p);
}

/// Random bodies (lengths and bytes) through every payload's decoder: an error or a value,
/// never a panic.
#[test]
fn random_bodies_never_make_a_decoder_panic() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut o = Observation::new_boxed();
    let mut g = GtFrame::new_boxed();
    let mut s = Segmentation::new_boxed();
    let mut m = MapView::new_boxed();
    let mut goal = LongTermGoal::new_boxed();
    let mut marks = FalseTargetMarks::new_boxed();
    let mut small = (
        Command::default(),
        StageReport::default(),
        EnvStatus::default(),
        Box::<EpisodeEnd>::default(),
        PlannerOverride::default(),
        PolicyStats::default(),
        ActionMsg::default(),
    );
    for _ in 0..3000 {
        let len = match rng.gen_range(0..4) {
            0 => rng.gen_range(0..64),
            1 => rng.gen_range(0..400),
            2 => rng.gen_range(0..40_000),
            _ => rng.gen_range(0..200_000),
        };
        let mut body = vec![0u8; len];
        rng.fill(&mut body[..]);
        // Plausible headers too: small sizes, so the length checks are reached.
        if len > 24 && rng.gen_bool(0.5) {
            body[12..16].copy_from_slice(&rng.gen_range(0u32..50).to_le_bytes());
            body[16..20].copy_from_slice(&rng.gen_range(0u32..50).to_le_bytes());
            body[20..24].copy_from_slice(&rng.gen_range(0u32..70).to_le_bytes());
        }
        let _ = o.decode(&body);
        let _ = g.decode(&body);
        let _ = s.decode(&body);
        let _ = m.decode(&body);
        let _ = goal.decode(&body);
        let _ = marks.decode(&body);
        let _ = small.0.decode(&body);
        let _ = small.1.decode(&body);
        let _ = small.2.decode(&body);
        let _ = small.3.decode(&body);
        let _ = small.4.decode(&body);
        let _ = small.5.decode(&body);
        let _ = small.6.decode(&body);
        let _ = MsgHeader::read(&body);
    }
}

#[test]
fn canonical_bodies_round_trip_for_the_large_types() {
    let mut s = Segmentation::new_boxed();
    s.clear(6, 5);
    s.num_detections = 2;
    s.detections[1].score = 0.5;
    s.category[7] = 3;
    let mut b = Vec::new();
    s.encode(&mut b);
    let mut back = Segmentation::new_boxed();
    back.decode(&b).unwrap();
    assert_eq!(back.detections[..2], s.detections[..2]);
    assert_eq!(back.category[..30], s.category[..30]);
    // A body that claims more detections than it carries is an error.
    b[20] = 9;
    assert!(back.decode(&b).is_err());
    let mut g = GtFrame::new_boxed();
    g.width = 3;
    g.height = 2;
    g.instance[5] = 77;
    let mut b = Vec::new();
    g.encode(&mut b);
    let mut gb = GtFrame::new_boxed();
    gb.decode(&b).unwrap();
    assert_eq!(gb.instance[5], 77);
    assert!(gb.decode(&b[..b.len() - 1]).is_err());
}
