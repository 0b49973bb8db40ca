//! A recording written by the tool, read back by the official Python `mcap` reader.

mod common;

use std::collections::BTreeMap;

use hydrobench_acquire::reader::Recording;

const SCRIPT: &str = r#"
import json, sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    s = r.get_summary()
    per_topic = {}
    decoded_ok = True
    raw_len_ok = True
    n = 0
    for schema, channel, message in r.iter_messages():
        n += 1
        per_topic[channel.topic] = per_topic.get(channel.topic, 0) + 1
        if channel.message_encoding == "json":
            decoded_ok = decoded_ok and isinstance(json.loads(message.data), dict)
        else:
            d = message.data
            want = 8 + (0 if d[4] & 2 else d[5])
            raw_len_ok = raw_len_ok and len(d) == want
    print(json.dumps({
        "messages": n,
        "statistics": s.statistics.message_count,
        "per_topic": per_topic,
        "channels": sorted(c.topic for c in s.channels.values()),
        "metadata": {m.name: dict(m.metadata) for m in r.iter_metadata()},
        "attachments": [[a.name, a.media_type, len(a.data)] for a in r.iter_attachments()],
        "decoded_json_ok": decoded_ok,
        "raw_len_ok": raw_len_ok,
    }))
"#;

#[test]
fn python_mcap_reader_sees_what_we_wrote() -> Result<(), Box<dyn std::error::Error>> {
    let python = common::python();
    let dir = tempfile::tempdir()?;
    let log = dir.path().join("in.log");
    std::fs::write(&log, common::every_kind_log())?;
    let mcap = dir.path().join("run.mcap");
    let st = common::bin()
        .args([
            "import",
            log.to_str().ok_or("utf8")?,
            "--out",
            mcap.to_str().ok_or("utf8")?,
        ])
        .args([
            "--operator",
            "ana",
            "--accumulator",
            "on",
            "--load-kg",
            "250",
            "--meta",
            "cycle=3",
        ])
        .output()?;
    assert!(
        st.status.success(),
        "import: {}",
        String::from_utf8_lossy(&st.stderr)
    );
    let out = std::process::Command::new(&python)
        .arg("-c")
        .arg(SCRIPT)
        .arg(&mcap)
        .output()?;
    assert!(
        out.status.success(),
        "python: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let py: serde_json::Value = serde_json::from_slice(&out.stdout)?;
    let rec = Recording::open(&mcap)?;
    assert_eq!(py["messages"].as_u64(), Some(rec.message_count));
    assert_eq!(py["statistics"].as_u64(), Some(rec.message_count));
    let mut topics: Vec<String> = rec.channels.iter().map(|c| c.topic.clone()).collect();
    topics.sort();
    assert_eq!(py["channels"], serde_json::json!(topics));
    for c in &rec.channels {
        assert_eq!(
            py["per_topic"][&c.topic].as_u64().unwrap_or(0),
            c.messages,
            "{}",
            c.topic
        );
    }
    let raw: u64 = rec
        .channels
        .iter()
        .filter(|c| c.topic.starts_with("/can/"))
        .map(|c| c.messages)
        .sum();
    assert_eq!(raw as usize, rec.frames.len());
    let meta: BTreeMap<String, BTreeMap<String, String>> =
        serde_json::from_value(py["metadata"].clone())?;
    assert_eq!(meta, rec.metadata);
    assert_eq!(meta["run"]["operator"], "ana");
    assert_eq!(meta["run"]["accumulator"], "on");
    assert_eq!(meta["run"]["load_kg"], "250");
    assert_eq!(meta["run"]["cycle"], "3");
    let att: Vec<(String, String, usize)> = serde_json::from_value(py["attachments"].clone())?;
    let ours: Vec<(String, String, usize)> = rec
        .attachments
        .iter()
        .map(|a| (a.name.clone(), a.media_type.clone(), a.data.len()))
        .collect();
    assert_eq!(att, ours);
    assert_eq!(att[0].0, "stand.dbc");
    assert_eq!(att[1].0, "stand.toml");
    assert_eq!(att[0].2, hydrobench_acquire::STAND_DBC.len());
    assert_eq!(py["decoded_json_ok"], true);
    assert_eq!(py["raw_len_ok"], true);
    Ok(())
}
