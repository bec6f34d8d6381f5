//! KTX2 cube maps: written with the whole mip chain in any [`OutputFormat`], and read back
//! (level 0) to re-filter an existing cube.
//!
//! The `ktx2` crate is a parser; it serialises the header, the level index and (what matters
//! most, because it is easy to get subtly wrong) the Basic data format descriptor, and the file
//! layout around them is assembled here. Layout, following the KTX 2.0 specification:
//!
//! ```text
//! header (80) | level index (24 per level, level 0 first) | DFD | key/value data
//! | level data, smallest level first, each aligned to lcm(texel size, 4)
//! ```
//!
//! Within a level the six faces follow each other in the order +X −X +Y −Y +Z −Z, each face
//! row by row from the top, as in [`CubeLevel`].

use std::io::Write;
use std::path::Path;

use ::ktx2::dfd::{Basic, Block};
use ::ktx2::{
    ColorModel, ColorPrimaries, Format, Header, Index, LevelIndex, Reader, TransferFunction,
};

use super::format::{decode_texels, encode_each};
use super::{write_atomically, EncodeStats, OutputFormat};
use crate::geometry::cube::FACES;
use crate::{CubeLevel, Cubemap, Error, Result};

mod checks;

/// The Vulkan format KTX2 names for `format`.
pub fn vk_format(format: OutputFormat) -> Format {
    match format {
        OutputFormat::Rgba32Float => Format::R32G32B32A32_SFLOAT,
        OutputFormat::Rgba16Float => Format::R16G16B16A16_SFLOAT,
        OutputFormat::Rgb9e5 => Format::E5B9G9R9_UFLOAT_PACK32,
        OutputFormat::B10g11r11 => Format::B10G11R11_UFLOAT_PACK32,
    }
}

/// Level data alignment: lcm(texel block size, 4) (KTX 2.0 §3.9.7); 16, 8, 4 and 4 bytes.
fn level_alignment(format: OutputFormat) -> u64 {
    lcm(format.texel_bytes() as u64, 4)
}

/// Encodes `cube` and writes it to `path` atomically (see [`write_atomically`]). The file is
/// streamed, not built in memory first: a 4096² rgba32f chain is 2 GiB.
pub fn write_ktx2(
    path: &Path,
    cube: &Cubemap,
    format: OutputFormat,
    key_values: &[(String, Vec<u8>)],
) -> Result<EncodeStats> {
    let layout = Layout::plan(cube, format, key_values)?;
    let mut stats = EncodeStats::default();
    write_atomically(path, |w| {
        stats = layout.write(w, cube)?;
        Ok(())
    })?;
    Ok(stats)
}

/// Streams the KTX2 file of `cube` into `w` (for callers that stage several outputs, see
/// [`stage_file`](super::stage_file)). Fails before writing a byte if the chain or the keys are
/// invalid (see [`encode_ktx2`]).
pub fn write_ktx2_to(
    w: &mut impl Write,
    cube: &Cubemap,
    format: OutputFormat,
    key_values: &[(String, Vec<u8>)],
) -> Result<EncodeStats> {
    Layout::plan(cube, format, key_values)?.write(w, cube)
}

/// Encodes `cube` as a KTX2 file in memory. `key_values` are added to the key/value data beside
/// an automatic `KTXwriter` entry (`"cubefilter <version>"`; a `KTXwriter` pair given here replaces
/// it). Values are stored as given: the KTX spec asks for a trailing NUL on string values.
///
/// Fails with [`Error::Settings`] on an empty, NUL-containing or repeated key, and with
/// [`Error::InvalidInput`] if the levels do not form a mip chain (each level
/// max(1, N₀ >> k), at most log₂ N₀ + 1 levels).
pub fn encode_ktx2(
    cube: &Cubemap,
    format: OutputFormat,
    key_values: &[(String, Vec<u8>)],
) -> Result<(Vec<u8>, EncodeStats)> {
    let layout = Layout::plan(cube, format, key_values)?;
    let mut bytes = Vec::with_capacity(layout.file_length as usize);
    let stats = layout.write(&mut bytes, cube)?;
    debug_assert_eq!(bytes.len() as u64, layout.file_length);
    Ok((bytes, stats))
}

/// Everything about the file except the texel data, computed before a byte is written.
struct Layout {
    format: OutputFormat,
    /// Header, level index, DFD and key/value data: the bytes before the first level.
    prefix: Vec<u8>,
    /// Level index entries, level 0 first.
    levels: Vec<LevelIndex>,
    file_length: u64,
}

impl Layout {
    fn plan(
        cube: &Cubemap,
        format: OutputFormat,
        key_values: &[(String, Vec<u8>)],
    ) -> Result<Self> {
        validate_chain(cube)?;
        let level_count = cube.levels.len();

        let (dfd, type_size) = Basic::from_format_with(
            vk_format(format),
            false, // straight alpha
            Some(TransferFunction::Linear),
            Some(ColorPrimaries::BT709),
            Some(ColorModel::RGBSDA),
        )
        .map_err(|e| {
            Error::InvalidInput(format!("cannot describe {} for KTX2: {e:?}", format.name()))
        })?;
        let dfd_block = Block::Basic(dfd).to_vec();
        let dfd_length = 4 + dfd_block.len() as u32;
        let kvd = key_value_data(key_values)?;

        let index_length = level_count * LevelIndex::LENGTH;
        let dfd_offset = (Header::LENGTH + index_length) as u32;
        let kvd_offset = dfd_offset + dfd_length;
        let prefix_length = kvd_offset as u64 + kvd.len() as u64;

        // Level data, smallest level first (so a streaming reader gets a usable low-res
        // image early), each level aligned; the index still lists level 0 first.
        let mut levels = vec![
            LevelIndex {
                byte_offset: 0,
                byte_length: 0,
                uncompressed_byte_length: 0
            };
            level_count
        ];
        let mut offset = prefix_length;
        for (k, level) in cube.levels.iter().enumerate().rev() {
            offset = offset.next_multiple_of(level_alignment(format));
            let n = level.face_size as u64;
            let length = FACES as u64 * n * n * format.texel_bytes() as u64;
            levels[k] = LevelIndex {
                byte_offset: offset,
                byte_length: length,
                uncompressed_byte_length: length,
            };
            offset += length;
        }
        let file_length = offset;

        let header = Header {
            format: Some(vk_format(format)),
            type_size,
            pixel_width: cube.face_size(),
            pixel_height: cube.face_size(),
            pixel_depth: 0,
            layer_count: 0,
            face_count: FACES as u32,
            level_count: level_count as u32,
            supercompression_scheme: None,
            index: Index {
                dfd_byte_offset: dfd_offset,
                dfd_byte_length: dfd_length,
                kvd_byte_offset: if kvd.is_empty() { 0 } else { kvd_offset },
                kvd_byte_length: kvd.len() as u32,
                // No supercompression, so no global data: both must be 0.
                sgd_byte_offset: 0,
                sgd_byte_length: 0,
            },
        };

        let mut prefix = Vec::with_capacity(prefix_length as usize);
        prefix.extend_from_slice(&header.as_bytes());
        for entry in &levels {
            prefix.extend_from_slice(&entry.as_bytes());
        }
        prefix.extend_from_slice(&dfd_length.to_le_bytes()); // dfdTotalSize counts itself
        prefix.extend_from_slice(&dfd_block);
        prefix.extend_from_slice(&kvd);
        debug_assert_eq!(prefix.len() as u64, prefix_length);
        Ok(Self {
            format,
            prefix,
            levels,
            file_length,
        })
    }

    fn write(&self, w: &mut impl Write, cube: &Cubemap) -> Result<EncodeStats> {
        let mut stats = EncodeStats::default();
        w.write_all(&self.prefix)?;
        let mut written = self.prefix.len() as u64;
        for (k, level) in cube.levels.iter().enumerate().rev() {
            let entry = &self.levels[k];
            let padding = entry.byte_offset - written;
            w.write_all(&[0u8; 16][..padding as usize])?;
            // A face at a time (two side by side) keeps the staging buffers small for large
            // levels.
            let faces: Vec<&[[f32; 4]]> = (0..FACES).map(|f| level.face(f)).collect();
            stats.clamped += encode_each(&faces, self.format, &mut |b| w.write_all(b))?;
            written = entry.byte_offset + entry.byte_length;
        }
        debug_assert_eq!(written, self.file_length);
        Ok(stats)
    }
}

/// A mip chain each of whose level k is max(1, N₀ >> k), at most ⌊log₂ N₀⌋ + 1 levels, each
/// level's texel count matching its face size: what KTX2 and DDS both require.
pub(crate) fn validate_chain(cube: &Cubemap) -> Result<()> {
    let Some(first) = cube.levels.first() else {
        return Err(Error::InvalidInput(
            "the cube map has no levels to write".into(),
        ));
    };
    let n0 = first.face_size;
    if n0 == 0 {
        return Err(Error::InvalidInput(
            "the cube map's level 0 has face size 0".into(),
        ));
    }
    let max_levels = (u32::BITS - n0.leading_zeros()) as usize; // ⌊log₂ N₀⌋ + 1
    if cube.levels.len() > max_levels {
        return Err(Error::InvalidInput(format!(
            "the cube map has {} levels, but a {n0}² cube has at most {max_levels}",
            cube.levels.len()
        )));
    }
    for (k, level) in cube.levels.iter().enumerate() {
        let expected = (n0 >> k).max(1);
        if level.face_size != expected {
            return Err(Error::InvalidInput(format!(
                "cube map level {k} is {0}×{0}, but a mip chain needs {expected}×{expected} (each level halves the last)",
                level.face_size
            )));
        }
        check_texel_count(k, level)?;
    }
    Ok(())
}

fn check_texel_count(k: usize, level: &CubeLevel) -> Result<()> {
    let n = level.face_size as usize;
    if level.texels.len() != FACES * n * n {
        return Err(Error::InvalidInput(format!(
            "cube map level {k} holds {} texels, but six {n}×{n} faces are {}",
            level.texels.len(),
            FACES * n * n
        )));
    }
    Ok(())
}

/// The key/value data: entries sorted by key (byte order, as the spec requires), each
/// `u32 keyAndValueByteLength`, key, NUL, value, then zero padding to a multiple of 4.
fn key_value_data(key_values: &[(String, Vec<u8>)]) -> Result<Vec<u8>> {
    let writer = (
        "KTXwriter".to_string(),
        format!("cubefilter {}\0", env!("CARGO_PKG_VERSION")).into_bytes(),
    );
    let mut entries: Vec<(&str, &[u8])> = Vec::with_capacity(key_values.len() + 1);
    for (key, value) in key_values {
        if key.is_empty() || key.contains('\0') {
            return Err(Error::Settings(format!(
                "KTX2 metadata key {key:?} must be non-empty and contain no NUL"
            )));
        }
        if key.starts_with('\u{feff}') {
            return Err(Error::Settings(format!(
                "KTX2 metadata key {key:?} must not start with a byte-order mark"
            )));
        }
        entries.push((key, value));
    }
    if !entries.iter().any(|(key, _)| *key == writer.0) {
        entries.push((&writer.0, &writer.1));
    }
    entries.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
    if let Some(pair) = entries.windows(2).find(|pair| pair[0].0 == pair[1].0) {
        return Err(Error::Settings(format!(
            "KTX2 metadata key {:?} is given twice",
            pair[0].0
        )));
    }

    let mut out = Vec::new();
    for (key, value) in entries {
        let length = key.len() + 1 + value.len();
        let length = u32::try_from(length).map_err(|_| {
            Error::Settings(format!(
                "KTX2 metadata value for {key:?} is larger than 4 GiB"
            ))
        })?;
        out.extend_from_slice(&length.to_le_bytes());
        out.extend_from_slice(key.as_bytes());
        out.push(0);
        out.extend_from_slice(value);
        out.resize(out.len().next_multiple_of(4), 0);
    }
    Ok(out)
}

fn lcm(a: u64, b: u64) -> u64 {
    fn gcd(a: u64, b: u64) -> u64 {
        if b == 0 {
            a
        } else {
            gcd(b, a % b)
        }
    }
    a / gcd(a, b) * b
}

/// Reads level 0 of a KTX2 cube map (any of the [`OutputFormat`]s, uncompressed, one cube, no
/// array) to re-filter it. Anything else is an [`Error::Input`] that says what the file is.
pub fn read_ktx2_cube(path: &Path) -> Result<CubeLevel> {
    let bytes = std::fs::read(path).map_err(|e| Error::Input {
        path: path.to_owned(),
        reason: e.to_string(),
    })?;
    parse_ktx2_cube(&bytes).map_err(|reason| Error::Input {
        path: path.to_owned(),
        reason,
    })
}

fn parse_ktx2_cube(bytes: &[u8]) -> std::result::Result<CubeLevel, String> {
    checks::check_dfd(bytes)?;
    let reader = Reader::new(bytes).map_err(|e| format!("not a valid KTX2 file ({e})"))?;
    let h = reader.header();
    checks::check_level_offsets(bytes, &h)?;
    if h.face_count != FACES as u32 {
        return Err(format!(
            "a KTX2 texture with {} face(s) is not a cube map (6 faces)",
            h.face_count
        ));
    }
    if h.layer_count > 1 {
        return Err(format!(
            "an array of {} cube maps; only a single cube can be re-filtered",
            h.layer_count
        ));
    }
    if h.pixel_depth > 1 {
        return Err(format!("a 3D texture (depth {})", h.pixel_depth));
    }
    if h.pixel_width != h.pixel_height {
        return Err(format!(
            "faces are {}×{}, but cube faces must be square",
            h.pixel_width, h.pixel_height
        ));
    }
    if let Some(scheme) = h.supercompression_scheme {
        return Err(format!(
            "supercompressed ({scheme:?}); only uncompressed KTX2 cubes can be read"
        ));
    }
    let format = match h.format {
        Some(Format::R32G32B32A32_SFLOAT) => OutputFormat::Rgba32Float,
        Some(Format::R16G16B16A16_SFLOAT) => OutputFormat::Rgba16Float,
        Some(Format::E5B9G9R9_UFLOAT_PACK32) => OutputFormat::Rgb9e5,
        Some(Format::B10G11R11_UFLOAT_PACK32) => OutputFormat::B10g11r11,
        other => {
            return Err(format!(
                "texel format {} is not supported; a cube to re-filter must be RGBA16F, RGBA32F, \
                 RGB9E5 or B10G11R11",
                other.map_or("undefined (0)".to_string(), |f| format!("{f:?}"))
            ))
        }
    };
    let n = h.pixel_width;
    let level0 = reader
        .levels()
        .next()
        .ok_or_else(|| "the file has no levels".to_string())?;
    let expected = FACES * n as usize * n as usize * format.texel_bytes();
    if level0.data.len() != expected {
        return Err(format!(
            "level 0 holds {} bytes, but six {n}×{n} {} faces are {expected}",
            level0.data.len(),
            format.name()
        ));
    }
    Ok(CubeLevel {
        face_size: n,
        texels: decode_texels(level0.data, format),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::format::F16_MAX;
    use ::ktx2::dfd::{ChannelTypeQualifiers, DataFormatFlags};
    use half::f16;

    /// A chain whose every value is distinct and not a small integer, so misplaced bytes show.
    fn chain(n0: u32, levels: usize) -> Cubemap {
        Cubemap {
            levels: (0..levels)
                .map(|k| {
                    let n = (n0 >> k).max(1);
                    CubeLevel::from_fn(n, |face, x, y| {
                        let base = (k * 1000 + face * 100) as f32 + 0.1;
                        [
                            base + x as f32 * 1.37,
                            base + y as f32 * 0.71,
                            1.0 / (1.0 + x as f32 + y as f32),
                            1.0,
                        ]
                    })
                })
                .collect(),
        }
    }

    fn decode_f32(bytes: &[u8]) -> Vec<f32> {
        bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect()
    }

    fn decode_f16(bytes: &[u8]) -> Vec<f32> {
        bytes
            .chunks_exact(2)
            .map(|b| f16::from_le_bytes(b.try_into().unwrap()).to_f32())
            .collect()
    }

    #[test]
    fn header_dfd_and_levels_read_back_rgba32f() {
        let cube = chain(8, 4);
        let keys = vec![(
            "cubefilter.plan".to_string(),
            b"{\"kernel\":\"cone\"}\0".to_vec(),
        )];
        let (bytes, stats) = encode_ktx2(&cube, OutputFormat::Rgba32Float, &keys).unwrap();
        assert_eq!(stats, EncodeStats { clamped: 0 });

        let reader = Reader::new(&bytes[..]).unwrap();
        let header = reader.header();
        assert_eq!(header.format, Some(Format::R32G32B32A32_SFLOAT));
        assert_eq!(header.format.unwrap().value(), 109);
        assert_eq!(header.type_size, 4);
        assert_eq!(
            (header.pixel_width, header.pixel_height, header.pixel_depth),
            (8, 8, 0)
        );
        assert_eq!(
            (header.layer_count, header.face_count, header.level_count),
            (0, 6, 4)
        );
        assert_eq!(header.supercompression_scheme, None);
        assert_eq!(
            (header.index.sgd_byte_offset, header.index.sgd_byte_length),
            (0, 0)
        );

        let dfd = reader.basic_dfd().unwrap();
        assert_eq!(dfd.color_model, Some(ColorModel::RGBSDA));
        assert_eq!(dfd.color_primaries, Some(ColorPrimaries::BT709));
        assert_eq!(dfd.transfer_function, Some(TransferFunction::Linear));
        assert_eq!(dfd.flags, DataFormatFlags::STRAIGHT_ALPHA);
        assert_eq!(dfd.bytes_planes, [16, 0, 0, 0, 0, 0, 0, 0]);
        let channels: Vec<u8> = dfd
            .sample_information
            .iter()
            .map(|s| s.channel_type)
            .collect();
        assert_eq!(channels, [0, 1, 2, 15]); // R G B A
        for (i, sample) in dfd.sample_information.iter().enumerate() {
            assert_eq!(sample.bit_offset, 32 * i as u16);
            assert_eq!(sample.bit_length.get(), 32);
            assert_eq!(
                sample.channel_type_qualifiers,
                ChannelTypeQualifiers::FLOAT | ChannelTypeQualifiers::SIGNED
            );
            assert_eq!(
                (sample.lower, sample.upper),
                ((-1.0f32).to_bits(), 1.0f32.to_bits())
            );
        }
        assert_eq!(reader.dfd_blocks().len(), 1);

        // Key/value data: sorted ("KTXwriter" < "cubefilter.plan" in byte order), 4-aligned.
        let kv: Vec<(&str, &[u8])> = reader.key_value_data().collect();
        assert_eq!(kv.len(), 2);
        assert_eq!(kv[0].0, "KTXwriter");
        assert_eq!(kv[1], ("cubefilter.plan", &b"{\"kernel\":\"cone\"}\0"[..]));
        assert_eq!(
            reader.writer(),
            Some(concat!("cubefilter ", env!("CARGO_PKG_VERSION"), "\0"))
        );
        assert_eq!(header.index.kvd_byte_offset % 4, 0);
        assert_eq!(header.index.kvd_byte_length % 4, 0);

        let levels: Vec<_> = reader.levels().collect();
        assert_eq!(levels.len(), 4);
        for (k, level) in levels.iter().enumerate() {
            let n = (8usize >> k).max(1);
            assert_eq!(level.data.len(), 6 * n * n * 16, "level {k}");
            assert_eq!(level.uncompressed_byte_length as usize, level.data.len());
            let expected: Vec<f32> = cube.levels[k].texels.iter().flatten().copied().collect();
            assert_eq!(
                decode_f32(level.data),
                expected,
                "level {k} must round-trip exactly"
            );
        }
    }

    #[test]
    fn level_data_is_smallest_first_and_aligned() {
        for (format, align) in [
            (OutputFormat::Rgba32Float, 16),
            (OutputFormat::Rgba16Float, 8),
        ] {
            let cube = chain(7, 3); // 7, 3, 1: odd sizes exercise the padding
                                    // A key whose length leaves the KVD at an odd multiple of 4.
            let keys = vec![("k".to_string(), vec![1u8, 2, 3, 4, 5])];
            let (bytes, _) = encode_ktx2(&cube, format, &keys).unwrap();
            let mut index = Vec::new();
            for k in 0..3 {
                let at = Header::LENGTH + k * LevelIndex::LENGTH;
                index.push(LevelIndex::from_bytes(
                    bytes[at..at + LevelIndex::LENGTH].try_into().unwrap(),
                ));
            }
            for entry in &index {
                assert_eq!(entry.byte_offset % align, 0, "{format:?}: {entry:?}");
            }
            assert!(
                index[2].byte_offset < index[1].byte_offset
                    && index[1].byte_offset < index[0].byte_offset
            );
            assert_eq!(
                index[0].byte_offset + index[0].byte_length,
                bytes.len() as u64
            );
            let kvd_end = {
                let h = Reader::new(&bytes[..]).unwrap().header();
                (h.index.kvd_byte_offset + h.index.kvd_byte_length) as u64
            };
            assert!(index[2].byte_offset >= kvd_end && index[2].byte_offset - kvd_end < align);
        }
    }

    #[test]
    fn rgba16f_rounds_and_clamps_past_the_half_float_ceiling() {
        let mut cube = chain(4, 3);
        cube.levels[0].set(2, 1, 3, [1e5, 65504.0, 65519.0, 1.0]);
        cube.levels[1].set(5, 0, 1, [-7e4, f32::INFINITY, 0.333, 1.0]);
        let (bytes, stats) = encode_ktx2(&cube, OutputFormat::Rgba16Float, &[]).unwrap();
        // 1e5, 65519 (which f16 would round to 65504 anyway, but it is past the ceiling),
        // −7e4 and +Inf.
        assert_eq!(stats, EncodeStats { clamped: 4 });

        let reader = Reader::new(&bytes[..]).unwrap();
        let header = reader.header();
        assert_eq!(header.format, Some(Format::R16G16B16A16_SFLOAT));
        assert_eq!(header.format.unwrap().value(), 97);
        assert_eq!(header.type_size, 2);
        assert_eq!(reader.basic_dfd().unwrap().bytes_planes[0], 8);
        assert!(reader
            .basic_dfd()
            .unwrap()
            .sample_information
            .iter()
            .all(|s| s.bit_length.get() == 16));
        assert_eq!(reader.key_value_data().count(), 1);

        for (k, level) in reader.levels().enumerate() {
            let n = (4usize >> k).max(1);
            assert_eq!(level.data.len(), 6 * n * n * 8);
            let got = decode_f16(level.data);
            let expected: Vec<f32> = cube.levels[k]
                .texels
                .iter()
                .flatten()
                .map(|&v| f16::from_f32(v.clamp(-F16_MAX, F16_MAX)).to_f32())
                .collect();
            assert_eq!(got, expected, "level {k}");
        }
        let level0 = decode_f16(reader.levels().next().unwrap().data);
        let at = cube.levels[0].index(2, 1, 3) * 4;
        assert_eq!(&level0[at..at + 4], &[65504.0, 65504.0, 65504.0, 1.0]);
    }

    #[test]
    fn one_texel_cube_and_single_level() {
        let cube = chain(1, 1);
        let (bytes, _) = encode_ktx2(&cube, OutputFormat::Rgba32Float, &[]).unwrap();
        let reader = Reader::new(&bytes[..]).unwrap();
        assert_eq!(
            (reader.header().pixel_width, reader.header().level_count),
            (1, 1)
        );
        assert_eq!(reader.levels().next().unwrap().data.len(), 6 * 16);
    }

    #[test]
    fn rejects_broken_chains_and_keys() {
        let mut bad = chain(8, 3);
        bad.levels[1] = CubeLevel::filled(3, [0.0; 4]);
        assert!(matches!(
            encode_ktx2(&bad, OutputFormat::Rgba32Float, &[]),
            Err(Error::InvalidInput(_))
        ));
        let mut too_many = chain(2, 2);
        too_many.levels.push(CubeLevel::filled(1, [0.0; 4]));
        assert!(matches!(
            encode_ktx2(&too_many, OutputFormat::Rgba32Float, &[]),
            Err(Error::InvalidInput(_))
        ));
        assert!(matches!(
            encode_ktx2(&Cubemap { levels: vec![] }, OutputFormat::Rgba32Float, &[]),
            Err(Error::InvalidInput(_))
        ));

        let cube = chain(2, 2);
        for keys in [
            vec![("".to_string(), vec![])],
            vec![("a\0b".to_string(), vec![])],
            vec![("x".to_string(), vec![1]), ("x".to_string(), vec![2])],
        ] {
            assert!(
                matches!(
                    encode_ktx2(&cube, OutputFormat::Rgba32Float, &keys),
                    Err(Error::Settings(_))
                ),
                "{keys:?}"
            );
        }
        // A caller's KTXwriter replaces the default one rather than duplicating the key.
        let keys = vec![("KTXwriter".to_string(), b"engine-bake 2\0".to_vec())];
        let (bytes, _) = encode_ktx2(&cube, OutputFormat::Rgba32Float, &keys).unwrap();
        assert_eq!(
            Reader::new(&bytes[..]).unwrap().writer(),
            Some("engine-bake 2\0")
        );
    }

    #[test]
    fn write_ktx2_matches_encode_ktx2() {
        let dir = crate::io::test_support::scratch_dir("ktx2-write");
        let path = dir.join("cube.ktx2");
        let cube = chain(16, 5);
        let keys = vec![("a".to_string(), b"b\0".to_vec())];
        let stats = write_ktx2(&path, &cube, OutputFormat::Rgba16Float, &keys).unwrap();
        let (bytes, encoded_stats) = encode_ktx2(&cube, OutputFormat::Rgba16Float, &keys).unwrap();
        assert_eq!(stats, encoded_stats);
        assert_eq!(std::fs::read(&path).unwrap(), bytes);
        assert_eq!(OutputFormat::Rgba16Float.name(), "rgba16f");
        assert_eq!(OutputFormat::Rgba32Float.name(), "rgba32f");
    }
}
