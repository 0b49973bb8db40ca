//! Emergency messages (CiA 301 7.2.7): a node's error code, error register and
//! manufacturer-specific bytes, decoded into text for the recording's `/events`.

/// A decoded emergency message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Emergency {
    /// The node that sent it.
    pub node: u8,
    /// The emergency error code (0x0000: error reset, the node is free of errors).
    pub code: u16,
    /// The error register (object 0x1001).
    pub register: u8,
    /// Manufacturer-specific error field (5 bytes).
    pub vendor: [u8; 5],
}

impl Emergency {
    /// The emergency message in `payload` from `node` (8 bytes; `None` otherwise).
    pub fn parse(node: u8, payload: &[u8]) -> Option<Emergency> {
        let b: &[u8; 8] = payload.try_into().ok()?;
        Some(Emergency {
            node,
            code: u16::from_le_bytes([b[0], b[1]]),
            register: b[2],
            vendor: [b[3], b[4], b[5], b[6], b[7]],
        })
    }

    /// The 8 bytes of this message.
    pub fn payload(&self) -> [u8; 8] {
        let c = self.code.to_le_bytes();
        let v = self.vendor;
        [c[0], c[1], self.register, v[0], v[1], v[2], v[3], v[4]]
    }

    /// One line for `/events`: `node 5 EMCY 0x5000 device hardware (error register 0x01:
    /// generic), vendor bytes 00 00 00 00 00`.
    pub fn describe(&self) -> String {
        let mut bits = Vec::new();
        for (bit, name) in REGISTER_BITS {
            if self.register & (1 << bit) != 0 {
                bits.push(name);
            }
        }
        let vendor: Vec<String> = self.vendor.iter().map(|b| format!("{b:02X}")).collect();
        format!(
            "node {} EMCY 0x{:04X} {} (error register 0x{:02X}{}{}), vendor bytes {}",
            self.node,
            self.code,
            code_text(self.code),
            self.register,
            if bits.is_empty() { "" } else { ": " },
            bits.join(", "),
            vendor.join(" ")
        )
    }
}

/// The error register's bits (CiA 301 7.5.2.2, object 0x1001).
const REGISTER_BITS: [(u8, &str); 7] = [
    (0, "generic"),
    (1, "current"),
    (2, "voltage"),
    (3, "temperature"),
    (4, "communication"),
    (5, "device profile specific"),
    (7, "manufacturer specific"),
];

/// What an emergency error code means (CiA 301 7.2.7.1, table 21): the exact code where
/// CiA 301 defines one, else its class.
pub fn code_text(code: u16) -> &'static str {
    match code {
        0x0000 => "error reset or no error",
        0x8110 => "CAN overrun (objects lost)",
        0x8120 => "CAN in error passive mode",
        0x8130 => "life guard error or heartbeat error",
        0x8140 => "recovered from bus off",
        0x8150 => "CAN-ID collision",
        0x8210 => "PDO not processed due to length error",
        0x8220 => "PDO length exceeded",
        0x8250 => "RPDO timeout",
        _ => match code >> 8 {
            0x00 => "error reset or no error",
            0x10 => "generic error",
            0x20 => "current",
            0x21 => "current, device input side",
            0x22 => "current inside the device",
            0x23 => "current, device output side",
            0x30 => "voltage",
            0x31 => "mains voltage",
            0x32 => "voltage inside the device",
            0x33 => "output voltage",
            0x40 => "temperature",
            0x41 => "ambient temperature",
            0x42 => "device temperature",
            0x50 => "device hardware",
            0x60 => "device software",
            0x61 => "internal software",
            0x62 => "user software",
            0x63 => "data set",
            0x70 => "additional modules",
            0x80 => "monitoring",
            0x81 => "communication",
            0x82 => "protocol error",
            0x90 => "external error",
            0xF0 => "additional functions",
            0xFF => "device specific",
            _ => "reserved error code",
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn emergency_frames_decode_into_text() {
        // 085#0050010000000000: node 5, code 0x5000 (device hardware), register 0x01.
        let e = Emergency::parse(5, &[0x00, 0x50, 0x01, 0, 0, 0, 0, 0]).expect("8 bytes");
        assert_eq!((e.code, e.register), (0x5000, 0x01));
        assert_eq!(
            e.describe(),
            "node 5 EMCY 0x5000 device hardware (error register 0x01: generic), vendor bytes 00 00 00 00 00"
        );
        assert_eq!(e.payload(), [0x00, 0x50, 0x01, 0, 0, 0, 0, 0]);
        let hb = Emergency::parse(7, &[0x30, 0x81, 0x11, 1, 2, 3, 4, 5]).expect("8 bytes");
        assert_eq!(
            hb.describe(),
            "node 7 EMCY 0x8130 life guard error or heartbeat error (error register 0x11: generic, communication), vendor bytes 01 02 03 04 05"
        );
        assert_eq!(code_text(0x0000), "error reset or no error");
        assert_eq!(code_text(0x4210), "device temperature");
        assert_eq!(Emergency::parse(5, &[0; 7]), None);
    }
}
