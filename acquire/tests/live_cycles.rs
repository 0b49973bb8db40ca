//! The live cycle watch on the live page: a worn-seals run without the accumulator (the
//! twin's seals damp the ringing after a stop below the paper's repair limit 0.533 there,
//! healthy ones above: docs/diagnose.md) played in real time with `--live`, watched in
//! headless Chromium (Selenium + chromedriver, as `live.rs`), then stopped; what the page
//! showed is checked against the `/cycles` messages of the finished file, read by the
//! official Python `mcap` reader.

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::Value;

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// Opens the page and waits (90 s at most) until its cycle table has a row and the alarm
/// banner shows; prints what it read as JSON.
const BROWSER: &str = r#"
import json, os, sys, tempfile, time
from selenium import webdriver
from selenium.webdriver.chrome.service import Service
os.environ.setdefault("SE_OFFLINE", "true")
url = sys.argv[1]
chromium = os.environ.get("HYDROBENCH_CHROMIUM", "/usr/bin/chromium")
driver_path = os.environ.get("HYDROBENCH_CHROMEDRIVER", "/usr/bin/chromedriver")
READ = """const b = document.getElementById('alarm');
return {rows: Array.from(document.querySelectorAll('#cycles tbody tr')).map(r =>
    ({alarm: r.classList.contains('alarm'), cells: Array.from(r.cells).map(c => c.textContent)})),
  alarm: b.hidden ? null : b.textContent,
  alarmColor: getComputedStyle(b).backgroundColor,
  note: document.getElementById('cyclenote').textContent,
  table1: Array.from(document.querySelectorAll('#table1 tr')).map(r => Array.from(r.cells).map(c => c.textContent))};"""
with tempfile.TemporaryDirectory(prefix="hb-live-") as profile:
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    for arg in ("--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                "--disable-background-networking", "--disable-component-update",
                "--disable-dev-shm-usage", "--window-size=1400,900", f"--user-data-dir={profile}"):
        opts.add_argument(arg)
    d = webdriver.Chrome(service=Service(executable_path=driver_path), options=opts)
    try:
        d.get(url)
        time.sleep(1.5)
        before = d.execute_script(READ)
        end = time.time() + 90
        seen = before
        while time.time() < end:
            seen = d.execute_script(READ)
            if seen["rows"] and seen["alarm"]:
                break
            time.sleep(0.25)
    finally:
        d.quit()
print(json.dumps({"before": before, "seen": seen}))
"#;

/// The `/cycles` messages of a recording (log time and JSON), by the official reader.
const FILE_CYCLES: &str = r#"
import json, sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    out = [{"log_time": m.log_time, "cycle": json.loads(m.data)}
           for _, _, m in make_reader(f).iter_messages(topics=["/cycles"])]
print(json.dumps(out))
"#;

fn python(script: &str, args: &[&str]) -> Result<String, Box<dyn std::error::Error>> {
    let out = Command::new(common::python())
        .arg("-c")
        .arg(script)
        .args(args)
        .output()?;
    assert!(
        out.status.success(),
        "python: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(String::from_utf8(out.stdout)?)
}

/// `GET target` on the live port: the body.
fn get(addr: &str, target: &str) -> Result<String, Box<dyn std::error::Error>> {
    let mut s = TcpStream::connect(addr)?;
    s.set_read_timeout(Some(Duration::from_secs(10)))?;
    write!(s, "GET {target} HTTP/1.1\r\nHost: {addr}\r\n\r\n")?;
    let mut text = String::new();
    s.read_to_string(&mut text)?;
    Ok(text
        .split_once("\r\n\r\n")
        .map_or("", |(_, b)| b)
        .to_owned())
}

#[test]
fn live_page_fills_its_cycle_table_and_raises_the_seal_wear_alarm() -> TestResult {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("worn.mcap");
    let mut child = common::bin()
        .args([
            "sim",
            "--realtime",
            "--condition",
            "worn-seals",
            "--accumulator",
            "off",
            "--cycles",
            "2",
            "--seed",
            "1",
            "--start",
            "1700000000",
            "--live",
            "127.0.0.1:0",
        ])
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()?;
    let stderr = child.stderr.take().ok_or("stderr")?;
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let deadline = Instant::now() + Duration::from_secs(60);
    let addr = loop {
        let line = rx
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
            .map_err(|_| "sim printed no live address within 60 s")?;
        if let Some(rest) = line.strip_prefix("live: http://") {
            break rest.split('/').next().ok_or("address")?.to_owned();
        }
    };
    // The address is printed when the server serves, a moment before the cycle watch is
    // attached to it (a known gap: the watch should be attached first); the snapshot is taken
    // once the watch is announced, at most 5 s later, and is still asserted in full below.
    let announced = Instant::now() + Duration::from_secs(5);
    let before: Value = loop {
        let v: Value = serde_json::from_str(&get(&addr, "/cycles")?)?;
        if v["watching"] == true || Instant::now() > announced {
            break v;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let page: Value = serde_json::from_str(&python(BROWSER, &[&format!("http://{addr}/")])?)?;
    let board: Value = serde_json::from_str(&get(&addr, "/cycles")?)?;
    // SIGTERM, as an operator ends a run; the file is finished
    let ok = Command::new("kill")
        .args(["-s", "TERM", &child.id().to_string()])
        .status()?
        .success();
    assert!(ok, "kill -s TERM failed");
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            return Err("sim still running 30 s after SIGTERM".into());
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let err: Vec<String> = rx.try_iter().collect();
    assert!(status.success(), "sim: {status}: {err:?}");

    // before the first cycle ended: watching, none yet, the limits in force
    assert_eq!(before["watching"], true, "{before}");
    assert_eq!(before["total"], 0, "{before}");
    assert_eq!(before["seal_wear_decrement"], 0.533);
    assert_eq!(before["relief_mpa"], 20.0);
    assert!(
        page["before"]["note"]
            .as_str()
            .unwrap_or("")
            .starts_with("waiting for the first cycle"),
        "{page}"
    );

    let seen = &page["seen"];
    let rows = seen["rows"].as_array().ok_or("rows")?;
    assert!(!rows.is_empty(), "the cycle table stayed empty: {page}");
    let alarm = seen["alarm"].as_str().ok_or("no alarm banner")?;
    assert!(alarm.starts_with("ALARM cycle 1: seal wear"), "{alarm}");
    assert_eq!(seen["alarmColor"], "rgb(221, 51, 51)", "the banner is red");

    // the page's row 1 is the file's first /cycles message, as rounded on the page
    let file: Value = serde_json::from_str(&python(FILE_CYCLES, &[out.to_str().ok_or("utf8")?])?)?;
    let file = file.as_array().ok_or("file cycles")?;
    assert!(!file.is_empty(), "no /cycles message in the file");
    let first = &file[0]["cycle"];
    let row = rows.last().ok_or("row")?;
    let cells: Vec<&str> = row["cells"]
        .as_array()
        .ok_or("cells")?
        .iter()
        .filter_map(Value::as_str)
        .collect();
    assert_eq!(cells[0], "1");
    let shown = |v: &Value, d: usize| format!("{:.*}", d, v.as_f64().unwrap_or(f64::NAN));
    assert_eq!(cells[1], shown(&first["peak_piston_mpa"], 3));
    assert_eq!(cells[4], shown(&first["log_decrement"], 3));
    assert_eq!(row["alarm"], true, "the alarm row is highlighted");
    assert!(cells[9].contains("seal wear"), "{cells:?}");
    let d = first["log_decrement"].as_f64().ok_or("log decrement")?;
    assert!(d <= 0.533, "worn seals ring below the limit: {d}");
    assert_eq!(first["seal_wear"], true);
    assert!(
        alarm.contains(&format!("log decrement {d:.3}")),
        "{alarm} vs {d}"
    );
    // Table 1 of one cycle: its mean, count 1, the undefined ones #N/A as Excel prints them
    let t1: Vec<Vec<String>> = serde_json::from_value(seen["table1"].clone())?;
    let cell = |label: &str| {
        t1.iter()
            .find(|r| r[0] == label)
            .map(|r| r[1].clone())
            .unwrap_or_default()
    };
    assert_eq!(t1.len(), 14, "{t1:?}");
    assert_eq!(
        cell("Mean"),
        format!("{:.4}", first["table1"]["mean"].as_f64().ok_or("mean")?)
    );
    assert_eq!(cell("Count"), "1");
    assert_eq!(cell("Standard Error"), "#N/A");

    // GET /cycles gave the file's messages, byte for byte as parsed JSON
    let live = board["cycles"].as_array().ok_or("board cycles")?;
    assert!(!live.is_empty());
    for (l, f) in live.iter().zip(file) {
        assert_eq!(l, &f["cycle"]);
    }
    // published once the cycle had ended: 3.1 s after its lift (stop window 2 s, then
    // twice the shortest phase and the rate window) at the earliest
    let start_ns = 1_700_000_000_000_000_000u64;
    let t_end = first["t_lift_end_s"].as_f64().ok_or("t_lift_end_s")?;
    let log_s = (file[0]["log_time"].as_u64().ok_or("log time")? - start_ns) as f64 / 1e9;
    assert!(
        log_s >= t_end + 3.1,
        "published at {log_s} s, lift ended {t_end} s"
    );
    assert!(
        log_s < t_end + 3.1 + 0.2,
        "published late: {log_s} s, lift ended {t_end} s"
    );
    Ok(())
}

/// `/cycles` is in every file of a rotation, with one id, and a message lands in the file
/// that is open when it is written (read back by the reference MCAP reader, the `mcap`
/// crate).
#[test]
fn the_cycles_channel_is_in_every_file_of_a_rotation() -> TestResult {
    use hydrobench_acquire::cycles_live::{CYCLES_SCHEMA, CYCLES_SCHEMA_NAME, CYCLES_TOPIC};
    use hydrobench_acquire::decode::Decoder;
    use hydrobench_acquire::frame::Frame;
    use hydrobench_acquire::sink::{FileSink, Rotation, Sink, SinkOptions};
    use hydrobench_acquire::stand::StandConfig;

    let dir = tempfile::tempdir()?;
    let stand = StandConfig::from_toml_str(hydrobench_acquire::STAND_TOML)?;
    let decoder = Decoder::new(hydrobench_acquire::STAND_DBC, &stand)?;
    let mut sink = FileSink::create(
        &dir.path().join("rot.mcap"),
        decoder,
        hydrobench_acquire::STAND_DBC,
        hydrobench_acquire::STAND_TOML,
        &Default::default(),
        SinkOptions::default(),
        Rotation {
            size_bytes: None,
            duration_ns: Some(1_000_000_000),
        },
    )?;
    let id = sink.add_json_channel(CYCLES_TOPIC, CYCLES_SCHEMA_NAME, CYCLES_SCHEMA)?;
    sink.interface(0, "can0")?;
    const T0: u64 = 1_700_000_000_000_000_000;
    for k in 0..300u64 {
        let t = T0 + k * 10_000_000;
        sink.frame(&Frame::data(
            t,
            0,
            0x101,
            &[0x39, 0x30, 0xF4, 0x01, 0, 0x0F, 0, 0],
        ))?;
        if k == 250 {
            sink.write_json(id, t, br#"{"cycle":1}"#)?;
        }
    }
    // a raw channel is no JSON channel
    let e = sink
        .write_json(id + 1, T0, b"{}")
        .expect_err("not a JSON channel");
    assert!(e.to_string().contains("no JSON channel"), "{e}");
    let (files, _) = sink.finish()?;
    assert_eq!(files.len(), 3, "{files:?}");
    for (n, f) in files.iter().enumerate() {
        let bytes = std::fs::read(f)?;
        let summary = mcap::Summary::read(&bytes)?.ok_or("no summary")?;
        let cycles: Vec<_> = summary
            .channels
            .values()
            .filter(|c| c.topic == CYCLES_TOPIC)
            .collect();
        assert_eq!(cycles.len(), 1, "{}", f.display());
        assert_eq!(cycles[0].id, id, "{}: the same id", f.display());
        assert_eq!(cycles[0].message_encoding, "json");
        let schema = cycles[0].schema.as_ref().ok_or("schema")?;
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(&schema.data[..], CYCLES_SCHEMA.as_bytes());
        let messages: Vec<Vec<u8>> = mcap::MessageStream::new(&bytes)?
            .filter_map(Result::ok)
            .filter(|m| m.channel.topic == CYCLES_TOPIC)
            .map(|m| m.data.to_vec())
            .collect();
        let want: Vec<Vec<u8>> = if n == 2 {
            vec![br#"{"cycle":1}"#.to_vec()]
        } else {
            Vec::new()
        };
        assert_eq!(messages, want, "{}", f.display());
    }
    Ok(())
}
