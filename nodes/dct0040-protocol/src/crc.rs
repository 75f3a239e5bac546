//! CRC-16/MODBUS.
//!
//! Parameters (Rocksoft model): width 16, poly 0x8005, init 0xFFFF, refin true,
//! refout true, xorout 0x0000, check 0x4B37 (the CRC of the ASCII bytes `"123456789"`).
//! On the wire it is sent low byte first, as Modbus RTU does.

/// CRC of the ASCII string `"123456789"` under CRC-16/MODBUS (the catalogue's check value).
pub const CRC16_MODBUS_CHECK: u16 = 0x4B37;

/// Reflected form of the polynomial 0x8005.
const POLY_REFLECTED: u16 = 0xA001;

/// Byte-wise lookup table, built at compile time.
const TABLE: [u16; 256] = build_table();

const fn build_table() -> [u16; 256] {
    let mut table = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = i as u16;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ POLY_REFLECTED
            } else {
                crc >> 1
            };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
}

/// Incremental CRC-16/MODBUS: `Crc16::new()`, `update` with each chunk, then `finish`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Crc16 {
    state: u16,
}

impl Default for Crc16 {
    fn default() -> Self {
        Self::new()
    }
}

impl Crc16 {
    /// A fresh CRC in its initial state (0xFFFF).
    pub const fn new() -> Self {
        Self { state: 0xFFFF }
    }

    /// Feeds `bytes` into the CRC.
    pub fn update(&mut self, bytes: &[u8]) {
        let mut crc = self.state;
        for &b in bytes {
            // `(crc ^ b) & 0xFF` is always < 256, so the index cannot go out of bounds.
            crc = (crc >> 8) ^ TABLE[usize::from((crc ^ u16::from(b)) as u8)];
        }
        self.state = crc;
    }

    /// The CRC of everything fed so far.
    pub const fn finish(self) -> u16 {
        self.state
    }
}

/// CRC-16/MODBUS of `bytes` in one call.
pub fn crc16_modbus(bytes: &[u8]) -> u16 {
    let mut crc = Crc16::new();
    crc.update(bytes);
    crc.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bit-by-bit reference implementation, to check the table.
    fn crc_bitwise(bytes: &[u8]) -> u16 {
        let mut crc: u16 = 0xFFFF;
        for &b in bytes {
            crc ^= u16::from(b);
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ POLY_REFLECTED
                } else {
                    crc >> 1
                };
            }
        }
        crc
    }

    #[test]
    fn check_value_of_123456789() {
        assert_eq!(crc16_modbus(b"123456789"), 0x4B37);
        assert_eq!(crc16_modbus(b"123456789"), CRC16_MODBUS_CHECK);
    }

    #[test]
    fn empty_input_is_init_value() {
        assert_eq!(crc16_modbus(&[]), 0xFFFF);
    }

    #[test]
    fn known_modbus_request() {
        // Modbus RTU "read holding registers" 01 03 00 00 00 0A -> CRC C5 CD (low byte first).
        assert_eq!(crc16_modbus(&[0x01, 0x03, 0x00, 0x00, 0x00, 0x0A]), 0xCDC5);
    }

    #[test]
    fn table_matches_bitwise_and_incremental_matches_one_shot() {
        let data: Vec<u8> = (0..=255u8).chain((0..=255u8).rev()).collect();
        assert_eq!(crc16_modbus(&data), crc_bitwise(&data));
        let mut inc = Crc16::new();
        for chunk in data.chunks(7) {
            inc.update(chunk);
        }
        assert_eq!(inc.finish(), crc16_modbus(&data));
    }
}
