//! What `ktx2::Reader` does not check, checked before and after it reads a file: fields
//! that would make it panic, and level offsets that overlap the file's own metadata.

use ::ktx2::Header;

/// Refuses a Khronos basic data format descriptor block whose texel block dimension byte is
/// 255 (a dimension of 256): `ktx2` 0.5 adds one to it in a `u8` and unwraps, a panic. The
/// walk follows the crate's own (blocks by their size, within the DFD's bounds) and leaves
/// any other fault for the reader to name.
pub(super) fn check_dfd(bytes: &[u8]) -> std::result::Result<(), String> {
    let u32_at = |at: usize| {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    let (Some(offset), Some(length)) = (u32_at(48), u32_at(52)) else {
        return Ok(());
    };
    let end = u64::from(offset) + u64::from(length);
    if end > bytes.len() as u64 {
        return Ok(());
    }
    let (mut at, end) = (offset as usize + 4, end as usize);
    while at + 8 <= end {
        let kind = u32_at(at).unwrap_or(u32::MAX);
        let version = u16::from_le_bytes([bytes[at + 4], bytes[at + 5]]);
        let size = u16::from_le_bytes([bytes[at + 6], bytes[at + 7]]) as usize;
        if size == 0 || at + size > end {
            return Ok(());
        }
        let basic = kind == 0 && version == 2 && size >= 16;
        if basic && bytes[at + 12..at + 16].contains(&255) {
            return Err(format!(
                "corrupt data format descriptor: texel block dimensions {:?} (255 is no \
                 stored dimension)",
                &bytes[at + 12..at + 16]
            ));
        }
        at += size;
    }
    Ok(())
}

/// Refuses a level index whose entries point into the header, the level index itself, the
/// DFD, the key/value data or the supercompression data: level data lies after all of them
/// (the KTX2 layout), and `ktx2::Reader` checks only that it ends within the file.
pub(super) fn check_level_offsets(bytes: &[u8], h: &Header) -> std::result::Result<(), String> {
    const ENTRY: u64 = 24;
    let levels = u64::from(h.level_count.max(1));
    let index_end = Header::LENGTH as u64 + levels * ENTRY;
    let ix = &h.index;
    let metadata_end = [
        index_end,
        u64::from(ix.dfd_byte_offset) + u64::from(ix.dfd_byte_length),
        u64::from(ix.kvd_byte_offset) + u64::from(ix.kvd_byte_length),
        ix.sgd_byte_offset.saturating_add(ix.sgd_byte_length),
    ]
    .into_iter()
    .max()
    .unwrap_or(index_end);
    for k in 0..levels {
        let at = (Header::LENGTH as u64 + k * ENTRY) as usize;
        let field = bytes
            .get(at..at + 16)
            .ok_or_else(|| "truncated level index".to_string())?;
        let offset = u64::from_le_bytes(field[..8].try_into().unwrap_or_default());
        let length = u64::from_le_bytes(field[8..].try_into().unwrap_or_default());
        if length > 0 && offset < metadata_end {
            return Err(format!(
                "corrupt level index: level {k}'s data starts at byte {offset}, inside the \
                 header, index and metadata (which end at byte {metadata_end})"
            ));
        }
    }
    Ok(())
}
