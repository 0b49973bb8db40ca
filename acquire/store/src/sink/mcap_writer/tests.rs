//! The chunk writer checked record by record against the `mcap` crate's writer.

use std::collections::BTreeMap;
use std::io::Cursor;

use mcap::records::{MessageHeader, Metadata, Record};
use mcap::{Attachment, WriteOptions};

use super::*;

/// The same calls on the crate's writer and on ours.
fn both(level: i32) -> (Vec<u8>, Vec<u8>) {
    let mut meta = BTreeMap::new();
    meta.insert("operator".to_owned(), "A. Tester".to_owned());
    meta.insert("load_kg".to_owned(), "250".to_owned());
    let mut crate_w = WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(level as u32)
        .compression_threads(0)
        .chunk_size(Some(4 << 20))
        .library("test")
        .create(Cursor::new(Vec::new()))
        .expect("crate writer");
    let mut ours = McapWriter::new(Vec::new(), "test", level, 4 << 20).expect("our writer");
    crate_w
        .write_metadata(&Metadata {
            name: "run".into(),
            metadata: meta.clone(),
        })
        .expect("metadata");
    ours.write_metadata("run", &meta).expect("metadata");
    crate_w
        .attach(&Attachment {
            log_time: 1,
            create_time: 2,
            name: "stand.dbc".into(),
            media_type: "text/x-dbc".into(),
            data: b"VERSION \"x\"".as_slice().into(),
        })
        .expect("attach");
    ours.attach(1, 2, "stand.dbc", "text/x-dbc", b"VERSION \"x\"")
        .expect("attach");
    let s1 = crate_w
        .add_schema("raw", "x-raw", b"layout")
        .expect("schema");
    assert_eq!(
        ours.add_schema("raw", "x-raw", b"layout").expect("schema"),
        s1
    );
    let s2 = crate_w
        .add_schema("json", "jsonschema", b"{}")
        .expect("schema");
    assert_eq!(
        ours.add_schema("json", "jsonschema", b"{}")
            .expect("schema"),
        s2
    );
    let c1 = crate_w
        .add_channel(s1, "/can/can0", "raw", &meta)
        .expect("ch");
    assert_eq!(
        ours.add_channel(s1, "/can/can0", "raw", &meta).expect("ch"),
        c1
    );
    let c2 = crate_w
        .add_channel(s2, "/decoded/X", "json", &BTreeMap::new())
        .expect("ch");
    assert_eq!(
        ours.add_channel(s2, "/decoded/X", "json", &BTreeMap::new())
            .expect("ch"),
        c2
    );
    // an unused channel: no message index, no statistics entry
    let c3 = crate_w
        .add_channel(s2, "/events", "json", &BTreeMap::new())
        .expect("ch");
    assert_eq!(
        ours.add_channel(s2, "/events", "json", &BTreeMap::new())
            .expect("ch"),
        c3
    );
    let mut seq = 0;
    for k in 0..3000u64 {
        let t = 1_700_000_000_000_000_000 + k * 500_000;
        for (ch, data) in [
            (c1, format!("raw{k}").into_bytes()),
            (c2, format!("{{\"v\":{}}}", k as f64 * 0.001).into_bytes()),
        ] {
            seq += 1;
            let header = MessageHeader {
                channel_id: ch,
                sequence: seq,
                log_time: t,
                publish_time: t,
            };
            crate_w.write_to_known_channel(&header, &data).expect("msg");
            ours.write_message(ch, seq, t, &data).expect("msg");
        }
        if k % 1000 == 999 {
            crate_w.flush().expect("flush");
            ours.flush().expect("flush");
        }
    }
    crate_w
        .write_metadata(&Metadata {
            name: "acquisition".into(),
            metadata: meta.clone(),
        })
        .expect("metadata");
    ours.write_metadata("acquisition", &meta).expect("metadata");
    crate_w.finish().expect("finish");
    ours.finish().expect("finish");
    (
        crate_w.into_inner().into_inner(),
        ours.into_inner().expect("inner"),
    )
}

/// Every record, chunks opened (their records listed inside); the fields that hold
/// file offsets (they follow from the compressed sizes, which differ between a stream
/// and a one-shot compression) and the data-section CRC are zeroed.
fn records(bytes: &[u8]) -> Vec<String> {
    let mut out = Vec::new();
    for r in mcap::read::LinearReader::new(bytes).expect("reader") {
        match r.expect("record (CRCs checked)") {
            Record::Chunk { header, data } => {
                let mut h = header.clone();
                h.compressed_size = 0;
                out.push(format!("chunk {h:?}"));
                for r in mcap::read::ChunkReader::new(header, &data).expect("chunk") {
                    out.push(format!("  {:?}", r.expect("record in chunk")));
                }
            }
            Record::ChunkIndex(mut c) => {
                c.compressed_size = 0;
                c.chunk_start_offset = 0;
                c.chunk_length = 0;
                c.message_index_offsets.values_mut().for_each(|v| *v = 0);
                out.push(format!("{c:?}"));
            }
            Record::MetadataIndex(mut m) => {
                m.offset = 0;
                out.push(format!("{m:?}"));
            }
            Record::SummaryOffset(mut o) => {
                o.group_start = 0;
                out.push(format!("{o:?}"));
            }
            Record::DataEnd(_) => out.push("DataEnd".into()),
            Record::Footer(_) => out.push("Footer".into()),
            other => out.push(format!("{other:?}")),
        }
    }
    out
}

#[test]
fn writes_the_records_the_mcap_crate_writes() {
    let (theirs, ours) = both(3);
    let (a, b) = (records(&theirs), records(&ours));
    assert!(a.len() > 6000, "{} records", a.len());
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x, y, "record {k}");
    }
    assert_eq!(a.len(), b.len());
    // the offsets are right: the summary leads to every chunk, message index,
    // attachment and metadata record
    let sa = mcap::Summary::read(&theirs)
        .expect("summary")
        .expect("some");
    let sb = mcap::Summary::read(&ours).expect("summary").expect("some");
    assert_eq!(sa.stats, sb.stats);
    assert_eq!(sb.chunk_indexes.len(), 3);
    for (ia, ib) in sa.chunk_indexes.iter().zip(&sb.chunk_indexes) {
        let xa = sa.read_message_indexes(&theirs, ia).expect("indexes");
        let xb = sb.read_message_indexes(&ours, ib).expect("indexes");
        let keys = |x: std::collections::HashMap<
            std::sync::Arc<mcap::Channel<'_>>,
            Vec<mcap::records::MessageIndexEntry>,
        >| {
            let mut v: Vec<_> = x
                .into_iter()
                .map(|(c, e)| (c.id, format!("{e:?}")))
                .collect();
            v.sort();
            v
        };
        assert_eq!(keys(xa), keys(xb));
    }
    for m in &sb.metadata_indexes {
        assert_eq!(
            mcap::read::metadata(&ours, m).expect("metadata").name,
            m.name
        );
    }
    for x in &sb.attachment_indexes {
        assert_eq!(
            mcap::read::attachment(&ours, x).expect("attachment").name,
            x.name
        );
    }
    let messages = |bytes: &[u8]| -> Vec<(u16, u32, u64, Vec<u8>)> {
        mcap::MessageStream::new(bytes)
            .expect("stream")
            .map(|m| {
                let m = m.expect("message");
                (m.channel.id, m.sequence, m.log_time, m.data.into_owned())
            })
            .collect()
    };
    assert_eq!(messages(&theirs), messages(&ours));
}
