//! Dynamixel protocol 1.0 packets as a device sees them: instructions in, status packets out.
//!
//! An instruction is `FF FF id length instruction params… checksum`, a status packet
//! `FF FF id length error params… checksum`, where `length` counts the parameters plus two and
//! the checksum is the complement of the low byte of the sum of every byte after `FF FF`.

/// Broadcast ID: every device listens, none answers on its own.
pub const BROADCAST_ID: u8 = 0xFE;
/// PING.
pub const PING: u8 = 0x01;
/// READ DATA: `address, length`.
pub const READ: u8 = 0x02;
/// SYNC READ (broadcast): `address, length, id…`; each ID answers in turn.
pub const SYNC_READ: u8 = 0x82;
/// BULK READ (broadcast): `0x00, (length, id, address)…`; each ID answers in turn.
pub const BULK_READ: u8 = 0x92;

/// An instruction packet.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Instruction {
    /// The addressed ID.
    pub id: u8,
    /// The instruction byte.
    pub instruction: u8,
    /// Its parameters.
    pub params: Vec<u8>,
}

/// The protocol 1.0 checksum of the bytes after `FF FF` (checksum excluded).
pub fn checksum(bytes: &[u8]) -> u8 {
    !bytes.iter().fold(0u8, |s, b| s.wrapping_add(*b))
}

/// The bytes of an instruction packet.
pub fn instruction_bytes(id: u8, instruction: u8, params: &[u8]) -> Vec<u8> {
    frame(id, instruction, params)
}

/// The bytes of a status packet of `id` with error byte `error`.
pub fn status_bytes(id: u8, error: u8, params: &[u8]) -> Vec<u8> {
    frame(id, error, params)
}

fn frame(id: u8, code: u8, params: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(params.len() + 6);
    out.extend([0xFF, 0xFF, id, (params.len() + 2) as u8, code]);
    out.extend(params);
    out.push(checksum(&out[2..]));
    out
}

/// Splits a byte stream into instruction packets, as a device on the bus does: bytes before
/// a header, and packets whose checksum fails, are dropped.
#[derive(Debug, Default)]
pub struct Decoder {
    buffer: Vec<u8>,
    /// Packets dropped for a bad checksum.
    pub bad_checksums: u64,
}

impl Decoder {
    /// Adds received bytes.
    pub fn push(&mut self, bytes: &[u8]) {
        self.buffer.extend_from_slice(bytes);
    }

    /// The next whole instruction, if one has arrived.
    pub fn next_instruction(&mut self) -> Option<Instruction> {
        loop {
            let start = self.buffer.windows(2).position(|w| w == [0xFF, 0xFF])?;
            self.buffer.drain(..start);
            // A run of 0xFF: the header is the last two before the ID.
            while self.buffer.len() > 2 && self.buffer[2] == 0xFF {
                self.buffer.remove(0);
            }
            if self.buffer.len() < 4 {
                return None;
            }
            let length = usize::from(self.buffer[3]);
            if length < 2 {
                self.buffer.drain(..2);
                continue;
            }
            let total = 4 + length;
            if self.buffer.len() < total {
                return None;
            }
            let packet: Vec<u8> = self.buffer.drain(..total).collect();
            if checksum(&packet[2..total - 1]) != packet[total - 1] {
                self.bad_checksums += 1;
                continue;
            }
            return Some(Instruction {
                id: packet[2],
                instruction: packet[4],
                params: packet[5..total - 1].to_vec(),
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_manuals_read_example_has_its_checksum() {
        // READ DATA of 1 byte at 0x2B from ID 1: FF FF 01 04 02 2B 01 CC.
        assert_eq!(
            instruction_bytes(1, READ, &[0x2B, 0x01]),
            [0xFF, 0xFF, 0x01, 0x04, 0x02, 0x2B, 0x01, 0xCC]
        );
        // Its status packet with value 0x20: FF FF 01 03 00 20 DB.
        assert_eq!(
            status_bytes(1, 0, &[0x20]),
            [0xFF, 0xFF, 0x01, 0x03, 0x00, 0x20, 0xDB]
        );
    }

    #[test]
    fn the_decoder_skips_noise_and_bad_checksums_and_waits_for_whole_packets() {
        let mut d = Decoder::default();
        let good = instruction_bytes(31, READ, &[36, 2]);
        let mut bad = instruction_bytes(32, READ, &[36, 2]);
        *bad.last_mut().unwrap() ^= 0x55;
        d.push(&[0x00, 0x13, 0xFF]);
        d.push(&bad);
        d.push(&good[..5]);
        assert_eq!(d.next_instruction(), None);
        d.push(&good[5..]);
        let got = d.next_instruction().unwrap();
        assert_eq!(
            (got.id, got.instruction, got.params),
            (31, READ, vec![36, 2])
        );
        assert_eq!(d.bad_checksums, 1);
        assert_eq!(d.next_instruction(), None);
    }
}

/// Dynamixel protocol 2.0 packets: `FF FF FD 00 id len_lo len_hi instruction params… crc_lo
/// crc_hi`, where the length counts the instruction, the parameters and the CRC, the CRC-16
/// (polynomial 0x8005) covers everything before it, and a `FF FF FD` inside the body is
/// followed by a stuffing `FD`. Status packets carry instruction `0x55` and an error byte.
pub mod v2 {
    use super::Instruction;

    /// The instruction byte of a status packet.
    pub const STATUS: u8 = 0x55;

    /// Protocol 2.0's CRC-16.
    pub fn crc16(bytes: &[u8]) -> u16 {
        let mut crc: u16 = 0;
        for &b in bytes {
            crc ^= u16::from(b) << 8;
            for _ in 0..8 {
                crc = if crc & 0x8000 != 0 {
                    (crc << 1) ^ 0x8005
                } else {
                    crc << 1
                };
            }
        }
        crc
    }

    /// Adds a stuffing `FD` after every `FF FF FD` of `body`.
    fn stuff(body: &[u8]) -> Vec<u8> {
        let mut out = Vec::with_capacity(body.len());
        for &b in body {
            out.push(b);
            if out.len() >= 3 && out[out.len() - 3..] == [0xFF, 0xFF, 0xFD] {
                out.push(0xFD);
            }
        }
        out
    }

    /// Removes the stuffing `FD` after every `FF FF FD` of `body`.
    fn unstuff(body: &[u8]) -> Vec<u8> {
        let mut out = Vec::with_capacity(body.len());
        let mut i = 0;
        while i < body.len() {
            out.push(body[i]);
            if out.len() >= 3
                && out[out.len() - 3..] == [0xFF, 0xFF, 0xFD]
                && body.get(i + 1) == Some(&0xFD)
            {
                i += 1;
            }
            i += 1;
        }
        out
    }

    fn frame(id: u8, code: u8, body: &[u8]) -> Vec<u8> {
        let body = stuff(body);
        let length = (body.len() + 3) as u16;
        let mut out = vec![0xFF, 0xFF, 0xFD, 0x00, id];
        out.extend(length.to_le_bytes());
        out.push(code);
        out.extend(&body);
        let crc = crc16(&out);
        out.extend(crc.to_le_bytes());
        out
    }

    /// The bytes of an instruction packet.
    pub fn instruction_bytes(id: u8, instruction: u8, params: &[u8]) -> Vec<u8> {
        frame(id, instruction, params)
    }

    /// The bytes of a status packet of `id` with error byte `error`.
    pub fn status_bytes(id: u8, error: u8, params: &[u8]) -> Vec<u8> {
        let mut body = vec![error];
        body.extend(params);
        frame(id, STATUS, &body)
    }

    /// Splits a byte stream into protocol 2.0 instruction packets; bytes before a header and
    /// packets whose CRC fails are dropped.
    #[derive(Debug, Default)]
    pub struct Decoder {
        buffer: Vec<u8>,
        /// Packets dropped for a bad CRC.
        pub bad_checksums: u64,
    }

    impl Decoder {
        /// Adds received bytes.
        pub fn push(&mut self, bytes: &[u8]) {
            self.buffer.extend_from_slice(bytes);
        }

        /// The next whole instruction, if one has arrived.
        pub fn next_instruction(&mut self) -> Option<Instruction> {
            loop {
                let start = self
                    .buffer
                    .windows(4)
                    .position(|w| w == [0xFF, 0xFF, 0xFD, 0x00])?;
                self.buffer.drain(..start);
                if self.buffer.len() < 7 {
                    return None;
                }
                let length = usize::from(u16::from_le_bytes([self.buffer[5], self.buffer[6]]));
                if length < 3 {
                    self.buffer.drain(..4);
                    continue;
                }
                let total = 7 + length;
                if self.buffer.len() < total {
                    return None;
                }
                let packet: Vec<u8> = self.buffer.drain(..total).collect();
                let crc = u16::from_le_bytes([packet[total - 2], packet[total - 1]]);
                if crc16(&packet[..total - 2]) != crc {
                    self.bad_checksums += 1;
                    continue;
                }
                return Some(Instruction {
                    id: packet[4],
                    instruction: packet[7],
                    params: unstuff(&packet[8..total - 2]),
                });
            }
        }
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn the_manuals_ping_has_its_crc_and_stuffing_round_trips() {
            // PING of ID 1: FF FF FD 00 01 03 00 01 19 4E.
            assert_eq!(
                instruction_bytes(1, 0x01, &[]),
                [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]
            );
            let params = [0x10, 0xFF, 0xFF, 0xFD, 0x20];
            let bytes = instruction_bytes(5, 0x03, &params);
            assert_eq!(bytes[5], 9, "the length counts the stuffing byte");
            let mut d = Decoder::default();
            d.push(&[0x00, 0xFF]);
            d.push(&bytes);
            let got = d.next_instruction().unwrap();
            assert_eq!((got.id, got.instruction), (5, 0x03));
            assert_eq!(got.params, params);
        }
    }
}
