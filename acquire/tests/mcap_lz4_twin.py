"""Rewrites the MCAP file argv[1] into argv[2] with the official Python writer (mcap 1.6,
lz4 4.4), every record kept, the chunks lz4-compressed (16 KiB): the lz4 twin of a
recording. Prints the number of messages. Used by acquire/tests/lz4.rs and
analyse/tests/end_to_end.rs.

With `--chunk-counts FILE`: prints, as a JSON list in file order, how many message records
each chunk of FILE holds (the chunks found by the official stream reader, each decompressed
with the `lz4` package and its records framed here: opcode u8, length u64), for
acquire/tests/lz4.rs.
"""
import json
import struct
import sys

from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer


def chunk_counts(path):
    import lz4.frame

    counts = []
    with open(path, "rb") as f:
        for record in StreamReader(f, emit_chunks=True).records:
            if isinstance(record, Chunk):
                assert record.compression == "lz4", record.compression
                inner = lz4.frame.decompress(record.data)
                pos, n = 0, 0
                while pos < len(inner):
                    opcode, length = struct.unpack_from("<BQ", inner, pos)
                    n += opcode == 0x05  # Message
                    pos += 9 + length
                counts.append(n)
    return counts


def twin(src, dst):
    with open(src, "rb") as f, open(dst, "wb") as o:
        r = make_reader(f)
        summary = r.get_summary()
        w = Writer(o, chunk_size=16 * 1024, compression=CompressionType.LZ4)
        w.start(profile=r.get_header().profile, library="python mcap lz4 twin")
        schemas = {i: w.register_schema(s.name, s.encoding, s.data) for i, s in summary.schemas.items()}
        channels = {
            i: w.register_channel(c.topic, c.message_encoding, schemas.get(c.schema_id, 0), dict(c.metadata))
            for i, c in summary.channels.items()
        }
        for m in r.iter_metadata():
            w.add_metadata(m.name, dict(m.metadata))
        for a in r.iter_attachments():
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        n = 0
        for _, channel, m in r.iter_messages(log_time_order=False):
            w.add_message(channels[channel.id], m.log_time, m.data, m.publish_time, m.sequence)
            n += 1
        w.finish()
    return n


if sys.argv[1] == "--chunk-counts":
    print(json.dumps(chunk_counts(sys.argv[2])))
else:
    print(twin(sys.argv[1], sys.argv[2]))
