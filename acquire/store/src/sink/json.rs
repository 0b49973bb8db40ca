//! The JSON text of a decoded message, written straight into the chunk (float formatting
//! was 11 % of an import: see [`NumberText`]).

use std::io::Write as _;

use super::wire::json_string;
use hydrobench_can::decode::{MessageInfo, Sample, SampleStatus};

/// The JSON text of decoded values: ryu's shortest round-trip text (valid JSON because
/// only finite values are Valid), with two shortcuts that give the same bytes:
/// integral values (counters, status bytes) are written as `<integer>.0` without ryu, and
/// the last text of each signal is kept per low byte of its raw value (a value is a
/// function of the signal's raw bits), so that a pressure that hovers around a level is
/// formatted once. (The profile of `import` had ryu at 18 % before.)
pub(super) struct NumberText {
    floats: ryu::Buffer,
    /// [`SLOTS_PER_SIGNAL`] entries per signal: raw value, text length (0 = empty), text.
    cache: Vec<(u64, u8, [u8; 24])>,
}

const SLOTS_PER_SIGNAL: usize = 256;

impl NumberText {
    pub(super) fn new(signals: usize) -> Self {
        NumberText {
            floats: ryu::Buffer::new(),
            cache: vec![(0, 0, [0; 24]); signals * SLOTS_PER_SIGNAL],
        }
    }

    /// Appends `value`, decoded from `raw` by signal `slot`.
    pub(super) fn push(&mut self, b: &mut Vec<u8>, slot: usize, raw: u64, value: f64) {
        // below 1e15 ryu writes an integral value as its digits and ".0"; -0.0 goes to ryu
        // (the cast, not f64::trunc, which is a libm call on baseline x86-64)
        if value.abs() < 1e15
            && (value as i64) as f64 == value
            && (value != 0.0 || value.is_sign_positive())
        {
            let mut digits = [0u8; 20];
            let mut n = value.abs() as u64;
            let mut k = digits.len();
            loop {
                k -= 1;
                digits[k] = b'0' + (n % 10) as u8;
                n /= 10;
                if n == 0 {
                    break;
                }
            }
            if value < 0.0 {
                b.push(b'-');
            }
            b.extend_from_slice(&digits[k..]);
            b.extend_from_slice(b".0");
            return;
        }
        let Some(entry) = self
            .cache
            .get_mut(slot * SLOTS_PER_SIGNAL + (raw as usize % SLOTS_PER_SIGNAL))
        else {
            b.extend_from_slice(self.floats.format_finite(value).as_bytes());
            return;
        };
        if entry.1 == 0 || entry.0 != raw {
            let text = self.floats.format_finite(value).as_bytes();
            entry.0 = raw;
            entry.1 = text.len() as u8;
            entry.2[..text.len()].copy_from_slice(text);
        }
        b.extend_from_slice(&entry.2[..usize::from(entry.1)]);
    }
}

/// What the decoded messages' text is made of, prepared once per recording: each
/// signal's key `"Name":` as JSON text (the name escaped here, once: a quote, backslash or
/// control character in a DBC long name stays valid JSON; an ordinary name is its own
/// bytes), and the [`NumberText`] of its values.
pub(super) struct DecodedText {
    /// The keys of every signal of every message, one after the other.
    keys: Vec<u8>,
    /// Per signal slot: where its key starts in `keys` and ends (after the `:`).
    key_at: Vec<(u32, u32)>,
    /// Per message: the slot of its first signal.
    first_slot: Vec<usize>,
    numbers: NumberText,
}

impl DecodedText {
    pub(super) fn new(messages: &[MessageInfo]) -> Self {
        let mut keys = Vec::new();
        let mut key_at = Vec::new();
        let mut first_slot = Vec::with_capacity(messages.len());
        for m in messages {
            first_slot.push(key_at.len());
            for s in &m.signals {
                let from = keys.len() as u32;
                keys.extend_from_slice(json_string(&s.name).as_bytes());
                keys.push(b':');
                key_at.push((from, keys.len() as u32));
            }
        }
        let numbers = NumberText::new(key_at.len());
        DecodedText {
            keys,
            key_at,
            first_slot,
            numbers,
        }
    }

    /// `"Name":` of signal `signal` of message `msg`.
    fn key(&self, slot: usize) -> &[u8] {
        let (from, to) = self.key_at[slot];
        &self.keys[from as usize..to as usize]
    }
}

/// Appends the decoded message `msg` of one frame: `{"Sig":value,...}`, then
/// `"source_address":N` for a J1939 message, then `"invalid":{"Sig":"why"}` when a
/// value is not a measurement. A J1939 marker or a failed extraction writes `null`; a
/// value outside its range or an unknown multiplexor value is written as read (a plot
/// shows it) and named in `invalid` (the analysis refuses it: it decodes the raw frames).
pub(super) fn decoded_json(
    b: &mut Vec<u8>,
    samples: &[Sample],
    msg: u16,
    source_address: Option<u8>,
    text: &mut DecodedText,
) {
    let first_slot = text.first_slot[usize::from(msg)];
    b.push(b'{');
    let mut all_valid = true;
    for (k, s) in samples.iter().enumerate() {
        if k > 0 {
            b.push(b',');
        }
        let slot = first_slot + usize::from(s.signal);
        b.extend_from_slice(text.key(slot));
        all_valid &= s.status == SampleStatus::Valid;
        if s.status == SampleStatus::Valid || s.status.keeps_value() {
            text.numbers.push(b, slot, s.raw, s.value);
        } else {
            b.extend_from_slice(b"null");
        }
    }
    if let Some(sa) = source_address {
        if !samples.is_empty() {
            b.push(b',');
        }
        // a Vec never fails to take bytes
        let _ = write!(b, "\"source_address\":{sa}");
    }
    if !all_valid {
        b.extend_from_slice(b",\"invalid\":{");
        let mut first = true;
        for s in samples.iter().filter(|s| s.status != SampleStatus::Valid) {
            if !first {
                b.push(b',');
            }
            first = false;
            b.extend_from_slice(text.key(first_slot + usize::from(s.signal)));
            b.push(b'"');
            b.extend_from_slice(s.status.as_str().as_bytes());
            b.push(b'"');
        }
        b.push(b'}');
    }
    b.push(b'}');
}

#[cfg(test)]
mod tests {
    use super::*;
    use hydrobench_can::decode::Decoder;
    use hydrobench_can::frame::Frame;
    use hydrobench_can::stand::StandConfig;

    #[test]
    fn a_long_name_with_a_backslash_and_a_tab_stays_valid_json() {
        // the long names carry a backslash, a tab and a quote-free Cyrillic letter;
        // the schema and every decoded message must parse, with the names as written
        let long = "Pressure\\Piston\tSide_\u{0416}";
        let dbc = format!(
            "VERSION \"\"\n\nBS_:\n\nBU_: ECU\n\nBO_ 100 M: 8 ECU\n SG_ P : 0|16@1+ (0.001,0) [0|40] \"MPa\" ECU\n SG_ Q : 16|8@1+ (1,0) [0|10] \"\" ECU\n\nBA_DEF_ SG_ \"SystemSignalLongSymbol\" STRING ;\nBA_ \"SystemSignalLongSymbol\" SG_ 100 P \"{long}\";\n"
        );
        let stand = StandConfig::from_toml_str("[stand]\nname = \"x\"\n").expect("stand");
        let d = Decoder::new(&dbc, &stand).expect("DBC");
        assert_eq!(
            d.messages()[0].signals[0].name,
            long,
            "the DBC parser kept the name"
        );
        let (schema, _) = super::super::wire::decoded_channel(&d.messages()[0]);
        let schema: serde_json::Value = serde_json::from_str(&schema).expect("schema is JSON");
        assert!(schema["properties"].get(long).is_some(), "{schema}");
        let mut text = DecodedText::new(d.messages());
        // P = 1.234 MPa, Q = 200 (out of range: named in "invalid")
        let frame = Frame::data(0, 0, 100, &[0xD2, 0x04, 200, 0, 0, 0, 0, 0]);
        let mut samples = Vec::new();
        let msg = d
            .decode(&frame, &mut |s| samples.push(s))
            .expect("known id");
        let mut b = Vec::new();
        decoded_json(&mut b, &samples, msg, None, &mut text);
        let v: serde_json::Value = serde_json::from_slice(&b).expect("message is JSON");
        assert_eq!(v[long], 1.234, "{v}");
        assert_eq!(v["Q"], 200.0, "{v}");
        assert_eq!(v["invalid"]["Q"], "out_of_range", "{v}");
    }

    #[test]
    fn number_text_writes_what_ryu_writes() {
        let mut numbers = NumberText::new(3);
        let mut ryu = ryu::Buffer::new();
        let mut values: Vec<(u64, f64)> = Vec::new();
        for raw in 0..70_000u64 {
            // the stand's scalings: 0.001 MPa, 0.01 deg - 180, 1/32 degC - 273, counters
            values.push((raw, raw as f64 * 0.001));
            values.push((
                raw,
                (raw as f64 * 0.01 - 180.0) * (std::f64::consts::PI / 180.0),
            ));
            values.push((raw, raw as f64 * 0.03125 - 273.0));
            values.push((raw, raw as f64));
            values.push((raw, -(raw as f64)));
        }
        for v in [
            0.0,
            -0.0,
            1e15 - 1.0,
            1e15,
            1e16,
            9_007_199_254_740_993.0,
            -1e300,
            5e-324,
        ] {
            values.push((10_000_000 + values.len() as u64, v));
        }
        // twice: the second pass reads the texts back from the cache
        for (k, (raw, v)) in values.iter().enumerate().chain(values.iter().enumerate()) {
            let mut b = Vec::new();
            // the same raw on the same slot must always carry the same value: slot by kind
            numbers.push(&mut b, k % 3, *raw + (k as u64 % 5) * 1_000_000, *v);
            assert_eq!(
                std::str::from_utf8(&b).expect("ascii"),
                ryu.format_finite(*v),
                "value {v:e}"
            );
        }
    }
}
