//! CRC-32 (ISO-HDLC, as zip, zlib and PNG use it) of output bytes: the checksum every zip
//! entry carries. zlib's own runs at about 2 GB/s here and was most of the cost of writing
//! a stored `.npz`; this one (crc32fast: carry-less multiply where the CPU has it) is
//! several times faster.

/// The CRC-32 of `data`, continuing from `value` (the CRC of what came before; 0 to start),
/// as `zlib.crc32(data, value)`.
///
/// ```
/// assert_eq!(dirinv_core::crc::crc32(b"123456789", 0), 0xCBF4_3926);
/// let whole = dirinv_core::crc::crc32(b"hello world", 0);
/// assert_eq!(dirinv_core::crc::crc32(b" world", dirinv_core::crc::crc32(b"hello", 0)), whole);
/// ```
pub fn crc32(data: &[u8], value: u32) -> u32 {
    let mut h = crc32fast::Hasher::new_with_initial(value);
    h.update(data);
    h.finalize()
}
