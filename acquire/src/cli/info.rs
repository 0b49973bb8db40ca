//! `hydrobench-acquire info`: channels, counts, time span, metadata and counters of a
//! recording, as text or JSON on stdout.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use hydrobench_acquire::reader::Recording;
use hydrobench_acquire::stand::Role;
use hydrobench_model::bench::key;

/// Arguments.
#[derive(clap::Args)]
pub struct Args {
    /// Recording.
    input: PathBuf,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

/// Prints the summary of the recording.
pub fn run(a: Args) -> Result<()> {
    let rec = Recording::open(&a.input)?;
    let text = if a.json {
        format!("{}\n", serde_json::to_string_pretty(&json(&a, &rec))?)
    } else {
        text(&a, &rec)
    };
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .context("writing to stdout")?;
    if rec.message_count == 0 {
        if let Some(u) = &rec.unsupported {
            bail!("no message of {} could be read: {u}", a.input.display());
        }
        if let Some(d) = rec.damage.as_ref().filter(|d| d.chunk_fault().is_some()) {
            bail!("no message of {} could be read: {d}", a.input.display());
        }
    }
    Ok(())
}

/// First and last frame time \[ns\].
fn span(rec: &Recording) -> Option<(u64, u64)> {
    rec.frames
        .first()
        .zip(rec.frames.last())
        .map(|(f, l)| (f.t_ns, l.t_ns))
}

fn json(a: &Args, rec: &Recording) -> serde_json::Value {
    let counters: BTreeMap<String, serde_json::Value> = rec
        .metadata
        .get("acquisition")
        .map(|m| {
            m.iter()
                .map(|(k, v)| {
                    let j = v
                        .parse::<u64>()
                        .map(serde_json::Value::from)
                        .unwrap_or_else(|_| v.clone().into());
                    (k.clone(), j)
                })
                .collect()
        })
        .unwrap_or_default();
    serde_json::json!({
        "file": a.input.display().to_string(),
        "damage": rec.damage.as_ref().map(ToString::to_string),
        "unsupported": rec.unsupported.as_ref().map(|u| serde_json::json!({
            "compressions": u.compressions, "chunks": u.chunks, "messages": u.messages,
            "text": u.to_string()})),
        "message_count": rec.message_count,
        "frames": rec.frames.len(),
        "interfaces": rec.interfaces,
        "channels": rec.channels.iter().map(|c| serde_json::json!({
            "id": c.id, "topic": c.topic, "message_encoding": c.message_encoding,
            "schema": c.schema_name, "messages": c.messages})).collect::<Vec<_>>(),
        "span": span(rec).map(|(a, b)| serde_json::json!({"first_ns": a, "last_ns": b, "duration_s": (b - a) as f64 / 1e9})),
        "counters": counters,
        "metadata": rec.metadata,
        "attachments": rec.attachments.iter().map(|x| serde_json::json!({
            "name": x.name, "media_type": x.media_type, "bytes": x.data.len()})).collect::<Vec<_>>(),
    })
}

/// The transducers' calibrations (`calibration.<role>.*` of the `run` record) and the tare
/// (the `tare` record), one line per role.
fn calibration_text(o: &mut String, rec: &Recording) {
    let empty = BTreeMap::new();
    let run = rec.metadata.get("run").unwrap_or(&empty);
    let get = |role: Role, what: &str| {
        run.get(&format!("{}{}.{what}", key::CALIBRATION_PREFIX, role.key()))
    };
    let calibrated: Vec<Role> = Role::ALL
        .into_iter()
        .filter(|r| get(*r, key::CALIBRATION_SERIAL).is_some())
        .collect();
    if !calibrated.is_empty() {
        let _ = writeln!(o, "calibration:");
        for r in calibrated {
            let field = |what| get(r, what).map_or("?", String::as_str);
            let _ = writeln!(
                o,
                "  {:14} serial {}, calibrated {}, {}",
                r.key(),
                field(key::CALIBRATION_SERIAL),
                field(key::CALIBRATION_DATE),
                field(key::CALIBRATION_CONVERSION)
            );
        }
    }
    if let Some(t) = rec.metadata.get(key::TARE_RECORD) {
        let window = t.get(key::TARE_WINDOW_MS).map_or("?", String::as_str);
        let _ = writeln!(
            o,
            "tare (first {window} ms, subtracted by the analysis, the decoded values are as measured):"
        );
        let zeros = hydrobench_acquire::tare::offsets(t).unwrap_or_default();
        for (r, zero) in zeros {
            let k = format!("{}{}", key::TARE_PREFIX, r.column());
            let field = |what: &str| t.get(&format!("{k}.{what}")).map_or("?", String::as_str);
            let num = |what: &str| {
                field(what)
                    .parse::<f64>()
                    .map_or_else(|_| "?".to_owned(), |x| format!("{x:.4}"))
            };
            let _ = writeln!(
                o,
                "  {:14} {zero:.4} {} ({} samples, SD {}, drift {})",
                r.key(),
                r.column_unit(),
                field("samples"),
                num("sd"),
                num("drift")
            );
        }
    }
}

fn text(a: &Args, rec: &Recording) -> String {
    let mut o = String::new();
    // Writing into a String cannot fail.
    let _ = writeln!(
        o,
        "{}: {} messages, {} frames on {}",
        a.input.display(),
        rec.message_count,
        rec.frames.len(),
        rec.interfaces.join(", ")
    );
    match &rec.damage {
        Some(d) => {
            let _ = writeln!(o, "DAMAGED: {d}");
        }
        None => {
            let _ = writeln!(o, "intact (indexed)");
        }
    }
    if let Some(u) = &rec.unsupported {
        let _ = writeln!(o, "NOT READ: {u}");
    }
    if let Some((s, e)) = span(rec) {
        let _ = writeln!(
            o,
            "time span: {:.6} s .. {:.6} s ({:.3} s)",
            s as f64 / 1e9,
            e as f64 / 1e9,
            (e - s) as f64 / 1e9
        );
    }
    let _ = writeln!(o, "channels:");
    for c in &rec.channels {
        let _ = writeln!(
            o,
            "  {:5} {:28} {:22} {:>10}",
            c.id, c.topic, c.message_encoding, c.messages
        );
    }
    calibration_text(&mut o, rec);
    for (name, m) in &rec.metadata {
        let _ = writeln!(o, "metadata {name}:");
        for (k, v) in m {
            let _ = writeln!(o, "  {k} = {v}");
        }
    }
    for x in &rec.attachments {
        let _ = writeln!(
            o,
            "attachment {} ({}, {} bytes)",
            x.name,
            x.media_type,
            x.data.len()
        );
    }
    o
}
