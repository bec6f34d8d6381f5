//! DDS cube maps through the `ddsfile` crate: written with the DX10 header extension and the
//! whole mip chain, and read back (level 0) to re-filter an existing cube.
//!
//! Layout (Microsoft's "DDS" programming guide): `"DDS "`, the 124-byte header, the 20-byte
//! DX10 header, then for each face +X −X +Y −Y +Z −Z its whole mip chain, largest level first,
//! rows top to bottom and tightly packed. The DX10 header says "cube" (`TEXTURECUBE`, array
//! size 1), and the legacy header says it again: `DDSCAPS2_CUBEMAP` with all six face bits,
//! because some loaders read only those.

use std::io::Write;
use std::path::Path;

use ddsfile::{
    AlphaMode, Caps2, D3D10ResourceDimension, D3DFormat, Dds, DxgiFormat, Header, Header10,
    MiscFlag,
};

use super::format::{decode_texels, encode_each};
use super::ktx2::validate_chain;
use super::{write_atomically, EncodeStats, OutputFormat};
use crate::geometry::cube::FACES;
use crate::{CubeLevel, Cubemap, Error, Result};

const MAGIC: &[u8; 4] = b"DDS ";

/// The DXGI format DDS names for `format`.
pub fn dxgi_format(format: OutputFormat) -> DxgiFormat {
    match format {
        OutputFormat::Rgba32Float => DxgiFormat::R32G32B32A32_Float,
        OutputFormat::Rgba16Float => DxgiFormat::R16G16B16A16_Float,
        OutputFormat::Rgb9e5 => DxgiFormat::R9G9B9E5_SharedExp,
        OutputFormat::B10g11r11 => DxgiFormat::R11G11B10_Float,
    }
}

/// The legacy cube flags: DDSCAPS2_CUBEMAP and every face present.
pub const CUBE_CAPS2: Caps2 = Caps2::CUBEMAP.union(Caps2::CUBEMAP_ALLFACES);

/// Encodes `cube` as DDS and writes it to `path` atomically (see [`write_atomically`]).
pub fn write_dds(path: &Path, cube: &Cubemap, format: OutputFormat) -> Result<EncodeStats> {
    validate_chain(cube)?;
    let mut stats = EncodeStats::default();
    write_atomically(path, |w| {
        stats = write_dds_to(w, cube, format)?;
        Ok(())
    })?;
    Ok(stats)
}

/// Streams the DDS file of `cube` into `w`, face by face, without building it in memory.
pub fn write_dds_to(
    w: &mut impl Write,
    cube: &Cubemap,
    format: OutputFormat,
) -> Result<EncodeStats> {
    validate_chain(cube)?;
    let n = cube.face_size();
    let dds_error = |e: ddsfile::Error| match e {
        ddsfile::Error::Io(io) => Error::Io(io),
        other => Error::Io(std::io::Error::other(other.to_string())),
    };
    let header = Header::new_dxgi(
        n,
        n,
        None,
        dxgi_format(format),
        Some(cube.levels.len() as u32),
        Some(FACES as u32),
        Some(CUBE_CAPS2),
    )
    .map_err(dds_error)?;
    let header10 = Header10::new(
        dxgi_format(format),
        true,
        D3D10ResourceDimension::Texture2D,
        1,
        AlphaMode::Unknown,
    );
    w.write_all(MAGIC)?;
    header.write(w).map_err(dds_error)?;
    header10.write(w).map_err(dds_error)?;
    let mut stats = EncodeStats::default();
    for face in 0..FACES {
        let levels: Vec<&[[f32; 4]]> = cube.levels.iter().map(|l| l.face(face)).collect();
        stats.clamped += encode_each(&levels, format, &mut |b| w.write_all(b))?;
    }
    Ok(stats)
}

/// Encodes `cube` as a DDS file in memory.
pub fn encode_dds(cube: &Cubemap, format: OutputFormat) -> Result<(Vec<u8>, EncodeStats)> {
    let mut bytes = Vec::new();
    let stats = write_dds_to(&mut bytes, cube, format)?;
    Ok((bytes, stats))
}

/// Reads level 0 of a DDS cube map to re-filter it: DX10 files in any of the
/// [`OutputFormat`]s, and legacy files in D3DFMT_A16B16G16R16F or A32B32G32R32F (what
/// CubeMapGen writes). Anything else is an [`Error::Input`] that says what the file is.
pub fn read_dds_cube(path: &Path) -> Result<CubeLevel> {
    let bytes = std::fs::read(path).map_err(|e| Error::Input {
        path: path.to_owned(),
        reason: e.to_string(),
    })?;
    parse_dds_cube(&bytes).map_err(|reason| Error::Input {
        path: path.to_owned(),
        reason,
    })
}

fn parse_dds_cube(bytes: &[u8]) -> std::result::Result<CubeLevel, String> {
    let dds = Dds::read(bytes).map_err(|e| format!("not a valid DDS file ({e})"))?;
    let format = match (&dds.header10, dds.get_d3d_format()) {
        (Some(h10), _) => match h10.dxgi_format {
            DxgiFormat::R32G32B32A32_Float => OutputFormat::Rgba32Float,
            DxgiFormat::R16G16B16A16_Float => OutputFormat::Rgba16Float,
            DxgiFormat::R9G9B9E5_SharedExp => OutputFormat::Rgb9e5,
            DxgiFormat::R11G11B10_Float => OutputFormat::B10g11r11,
            other => return Err(unsupported(&format!("DXGI_FORMAT {other:?}"))),
        },
        (None, Some(D3DFormat::A32B32G32R32F)) => OutputFormat::Rgba32Float,
        (None, Some(D3DFormat::A16B16G16R16F)) => OutputFormat::Rgba16Float,
        (None, Some(other)) => return Err(unsupported(&format!("D3DFMT {other:?}"))),
        (None, None) => return Err(unsupported("an unrecognised pixel format")),
    };
    let is_cube = match &dds.header10 {
        Some(h10) => h10.misc_flag.contains(MiscFlag::TEXTURECUBE),
        None => dds.header.caps2.contains(CUBE_CAPS2),
    };
    if !is_cube {
        return Err(
            "not a cube map (neither the DX10 TEXTURECUBE flag nor the six DDSCAPS2 \
                    cube face flags are set)"
                .into(),
        );
    }
    if let Some(h10) = dds.header10.as_ref().filter(|h| h.array_size > 1) {
        return Err(format!(
            "an array of {} cube maps; only a single cube can be re-filtered",
            h10.array_size
        ));
    }
    let (w, h) = (dds.get_width(), dds.get_height());
    if w != h {
        return Err(format!("faces are {w}×{h}, but cube faces must be square"));
    }
    if w == 0 {
        return Err("faces are 0×0".into());
    }
    let volume = dds.header.caps2.contains(Caps2::VOLUME)
        || dds
            .header10
            .as_ref()
            .is_some_and(|h| h.resource_dimension == D3D10ResourceDimension::Texture3D);
    if volume || dds.get_depth() > 1 {
        return Err(format!(
            "a volume texture (depth {}); only a cube map can be re-filtered",
            dds.get_depth()
        ));
    }
    // A w×w face has at most log2(w) + 1 levels; a larger count is refused before any loop.
    let levels = dds.get_num_mipmap_levels().max(1);
    let most = u32::BITS - w.leading_zeros();
    if levels > most {
        return Err(format!(
            "its header declares {levels} mip levels, but a {w}×{w} face has at most {most}"
        ));
    }
    // Each face's chain, in u64: ddsfile's own stride is u32 and overflows past 2 GiB.
    let texel = format.texel_bytes() as u64;
    let face_stride: u64 = (0..levels)
        .map(|k| {
            let m = (w as u64 >> k.min(63)).max(1);
            m.saturating_mul(m).saturating_mul(texel)
        })
        .fold(0u64, u64::saturating_add);
    // Exactly: more data than the header implies means the header is wrong (a 1×1 header
    // over 16² faces, say), and what its texels are cannot be known.
    let needed = face_stride.saturating_mul(FACES as u64);
    let held = dds.data.len() as u64;
    if held != needed {
        return Err(format!(
            "{}: the data holds {held} bytes, but six {w}×{w} faces with {levels} level(s) of \
             {} are {needed}",
            if held < needed {
                "truncated"
            } else {
                "corrupt header or trailing data"
            },
            format.name()
        ));
    }
    let level0 = w as usize * w as usize * texel as usize;
    let mut texels = Vec::with_capacity(FACES * w as usize * w as usize);
    for face in 0..FACES {
        let start = face * face_stride as usize;
        texels.extend(decode_texels(&dds.data[start..start + level0], format));
    }
    Ok(CubeLevel {
        face_size: w,
        texels,
    })
}

fn unsupported(what: &str) -> String {
    format!(
        "texel format {what} is not supported; a cube to re-filter must be RGBA16F, RGBA32F, \
         RGB9E5 or R11G11B10"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain(n0: u32) -> Cubemap {
        let mut levels = vec![];
        let mut n = n0;
        loop {
            let k = levels.len();
            levels.push(CubeLevel::from_fn(n, |f, x, y| {
                [(k * 100 + f * 10) as f32 + x as f32, y as f32, 0.5, 1.0]
            }));
            if n == 1 {
                break;
            }
            n /= 2;
        }
        Cubemap { levels }
    }

    #[test]
    fn round_trips_level_0_in_every_format() {
        let cube = chain(4);
        for format in OutputFormat::ALL {
            let (bytes, stats) = encode_dds(&cube, format).unwrap();
            assert_eq!(stats.clamped, 0);
            assert_eq!(
                bytes.len(),
                4 + 124 + 20 + 6 * (16 + 4 + 1) * format.texel_bytes()
            );
            let level = parse_dds_cube(&bytes).unwrap();
            assert_eq!(level, cube.levels[0], "{format:?}");
        }
    }

    #[test]
    fn truncated_and_flat_files_are_refused() {
        let (bytes, _) = encode_dds(&chain(4), OutputFormat::Rgba16Float).unwrap();
        let err = parse_dds_cube(&bytes[..bytes.len() - 1]).unwrap_err();
        assert!(err.contains("truncated"), "{err}");
        assert!(parse_dds_cube(&bytes[..100]).is_err());
        assert!(parse_dds_cube(b"DDS").is_err());
    }
}
