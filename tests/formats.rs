//! Output formats bit for bit: the RGB9E5 and B10G11R11 encoders against hand-computed values
//! (ceilings and tiny values included), the KTX2 structure as Khronos `ktx validate` checks
//! it, DDS as `ddsfile` and the raw header bytes see it, and clamping counted into the report.

mod common;

use common::{cubefilter, run_ok, scratch};
use cubefilter::io::{
    decode_b10g11r11, decode_rgb9e5, decode_texels, encode_b10g11r11, encode_dds, encode_ktx2,
    encode_rgb9e5, read_dds_cube, read_ktx2_cube, vk_format, write_exr, Image, OutputFormat,
    RGB9E5_MAX, UFLOAT10_MAX, UFLOAT11_MAX,
};
use cubefilter::{CubeLevel, Cubemap};

/// RGB9E5 texel from its fields: R bits 0–8, G 9–17, B 18–26, exponent 27–31.
fn rgb9e5(r: u32, g: u32, b: u32, e: u32) -> u32 {
    r | g << 9 | b << 18 | e << 27
}

/// B10G11R11 texel from its three codes: R bits 0–10, G 11–21, B 22–31.
fn b10g11r11(r: u32, g: u32, b: u32) -> u32 {
    r | g << 11 | b << 22
}

#[test]
fn rgb9e5_matches_hand_computed_values() {
    let p = |e: i32| 2f32.powi(e);
    // (input, texel, channels clamped, decoded)
    let cases: [([f32; 3], u32, u32, [f32; 3]); 11] = [
        // max 1 → exponent 16, step 2⁻⁸: mantissas 256, 128, 64.
        (
            [1.0, 0.5, 0.25],
            rgb9e5(256, 128, 64, 16),
            0,
            [1.0, 0.5, 0.25],
        ),
        // The ceiling itself: 511 · 2⁷.
        (
            [65408.0, 0.0, 0.0],
            rgb9e5(511, 0, 0, 31),
            0,
            [65408.0, 0.0, 0.0],
        ),
        // Past it, every channel is clamped to it (65408.5 too).
        (
            [1e6, 70000.0, 65408.5],
            rgb9e5(511, 511, 511, 31),
            3,
            [65408.0; 3],
        ),
        // The smallest value: mantissa 1 at exponent 0 is 2⁻²⁴.
        (
            [p(-24), 0.0, 0.0],
            rgb9e5(1, 0, 0, 0),
            0,
            [p(-24), 0.0, 0.0],
        ),
        // Half of it rounds half up (floor(x + ½)), a quarter of it to zero.
        (
            [p(-25), 0.0, 0.0],
            rgb9e5(1, 0, 0, 0),
            0,
            [p(-24), 0.0, 0.0],
        ),
        ([p(-26), 0.0, 0.0], 0, 0, [0.0; 3]),
        // 1.999 needs mantissa 512 at exponent 16, so the exponent goes up: 256 · 2⁻⁷ = 2.
        ([1.999, 0.0, 0.0], rgb9e5(256, 0, 0, 17), 0, [2.0, 0.0, 0.0]),
        // Negative and NaN are clamped to 0; max 3 → exponent 17, step 2⁻⁷: 3 → 384.
        (
            [-1.0, f32::NAN, 3.0],
            rgb9e5(0, 0, 384, 17),
            2,
            [0.0, 0.0, 3.0],
        ),
        ([0.0, 0.0, 0.0], 0, 0, [0.0; 3]),
        // A channel far below the largest loses its bits: 1e-3 · 256 + ½ < 1.
        ([1.0, 1e-3, 0.0], rgb9e5(256, 0, 0, 16), 0, [1.0, 0.0, 0.0]),
        // 100 → exponent 22 (2⁶ ≤ 100 < 2⁷), step 2⁻²: 400; 0.3 → floor(1.7) = 1 → 0.25.
        (
            [100.0, 0.3, 7.0],
            rgb9e5(400, 1, 28, 22),
            0,
            [100.0, 0.25, 7.0],
        ),
    ];
    for (input, texel, clamped, decoded) in cases {
        assert_eq!(
            encode_rgb9e5(input),
            (texel, clamped),
            "{input:?}: got {:#010x}, want {texel:#010x}",
            encode_rgb9e5(input).0
        );
        assert_eq!(decode_rgb9e5(texel), decoded, "{texel:#010x}");
    }
    assert_eq!(RGB9E5_MAX, 65408.0);
}

#[test]
fn b10g11r11_matches_hand_computed_values() {
    let p = |e: i32| 2f32.powi(e);
    // 11-bit codes are exponent << 6 | mantissa, 10-bit codes exponent << 5 | mantissa.
    let one11 = 15 << 6; // 1.0 = 2⁰: biased exponent 15
    let one10 = 15 << 5;
    let max11 = 30 << 6 | 63; // (1 + 63/64) · 2¹⁵ = 65024
    let max10 = 30 << 5 | 31; // (1 + 31/32) · 2¹⁵ = 64512
    let cases: [([f32; 3], u32, u32, [f32; 3]); 12] = [
        ([1.0, 1.0, 1.0], b10g11r11(one11, one11, one10), 0, [1.0; 3]),
        // The ceilings themselves, and past them.
        (
            [65024.0, 65024.0, 64512.0],
            b10g11r11(max11, max11, max10),
            0,
            [65024.0, 65024.0, 64512.0],
        ),
        (
            [65025.0, 1e9, 64513.0],
            b10g11r11(max11, max11, max10),
            3,
            [65024.0, 65024.0, 64512.0],
        ),
        // 65000 is below R's ceiling and rounds to it; B's ceiling is lower, so 65000 clamps.
        (
            [65000.0, 0.0, 65000.0],
            b10g11r11(max11, 0, max10),
            1,
            [65024.0, 0.0, 64512.0],
        ),
        // 0.1 = 1.6 · 2⁻⁴: exponent 11, mantissa 0.6 · 64 = 38.4 → 38: 0.099609375.
        (
            [0.1, 0.0, 0.0],
            b10g11r11(11 << 6 | 38, 0, 0),
            0,
            [0.099_609_375, 0.0, 0.0],
        ),
        // Smallest denormals: 2⁻¹⁴/64 = 2⁻²⁰ for R and G, 2⁻¹⁴/32 = 2⁻¹⁹ for B.
        (
            [p(-20), p(-20), p(-19)],
            b10g11r11(1, 1, 1),
            0,
            [p(-20), p(-20), p(-19)],
        ),
        // Below half of it: zero. Exactly half, or one and a half: ties to even (0 and 2).
        ([p(-22), p(-21), 0.0], 0, 0, [0.0; 3]),
        (
            [3.0 * p(-21), 0.0, 0.0],
            b10g11r11(2, 0, 0),
            0,
            [p(-19), 0.0, 0.0],
        ),
        // The smallest normal (2⁻¹⁴) and the largest denormal (63 · 2⁻²⁰).
        (
            [p(-14), 63.0 * p(-20), 0.0],
            b10g11r11(1 << 6, 63, 0),
            0,
            [p(-14), 63.0 * p(-20), 0.0],
        ),
        // Ties to even in the normal range: 1 + 1/128 → 1; 1 + 3/128 → 1 + 2/64.
        (
            [1.0 + 1.0 / 128.0, 1.0 + 3.0 / 128.0, 1.0 + 3.0 / 64.0],
            b10g11r11(one11, one11 + 2, one10 + 2),
            0,
            [1.0, 1.0 + 2.0 / 64.0, 1.0 + 2.0 / 32.0],
        ),
        // A mantissa that rounds up carries into the exponent: 1.999 → 2.
        (
            [1.999, 0.0, 0.0],
            b10g11r11(16 << 6, 0, 0),
            0,
            [2.0, 0.0, 0.0],
        ),
        // Negative and NaN become 0 and count as clamped.
        ([-5.0, f32::NAN, 0.0], 0, 2, [0.0; 3]),
    ];
    for (input, texel, clamped, decoded) in cases {
        assert_eq!(
            encode_b10g11r11(input),
            (texel, clamped),
            "{input:?}: got {:#010x}, want {texel:#010x}",
            encode_b10g11r11(input).0
        );
        assert_eq!(decode_b10g11r11(texel), decoded, "{texel:#010x}");
    }
    assert_eq!((UFLOAT11_MAX, UFLOAT10_MAX), (65024.0, 64512.0));
}

/// A chain whose values are distinct, within every format's range, and include the extremes.
fn chain(n0: u32) -> Cubemap {
    let mut levels = Vec::new();
    let mut n = n0;
    loop {
        let k = levels.len() as f32;
        levels.push(CubeLevel::from_fn(n, |face, x, y| {
            [
                face as f32 * 10.0 + x as f32 + k * 0.5,
                1.0 / (1.0 + y as f32 + k),
                (x * y) as f32 * 3.25 + 0.001,
                1.0,
            ]
        }));
        if n == 1 {
            break;
        }
        n /= 2;
    }
    Cubemap { levels }
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap())
}

fn u64_at(bytes: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap())
}

/// What `ktx validate` checks of an uncompressed cube, on the raw bytes, plus a read-back with
/// `ktx2::Reader`.
#[test]
fn ktx2_structure_is_what_ktx_validate_checks() {
    for format in OutputFormat::ALL {
        for n0 in [8u32, 7, 1] {
            let cube = chain(n0);
            let keys = vec![
                ("cubefilter.plan".to_string(), b"{}\0".to_vec()),
                ("a-key".to_string(), b"odd length\0".to_vec()),
            ];
            let (bytes, stats) = encode_ktx2(&cube, format, &keys).unwrap();
            assert_eq!(stats.clamped, 0, "{format:?}");
            let what = format!("{format:?} {n0}²");
            check_ktx2_header(&bytes, format, n0, cube.levels.len(), &what);
            let kvd = check_ktx2_index(&bytes, format, cube.levels.len(), &what);
            check_ktx2_key_values(&bytes, kvd.clone(), &what);
            check_ktx2_levels(&bytes, &cube, format, kvd.end, &what);
            check_ktx2_reader(&bytes, &cube, format, &what);
        }
    }
}

/// Identifier and header of a KTX2 cube of `levels` levels over `n0`² faces.
fn check_ktx2_header(bytes: &[u8], format: OutputFormat, n0: u32, levels: usize, what: &str) {
    assert_eq!(&bytes[..12], b"\xabKTX 20\xbb\r\n\x1a\n", "{what}");
    let vk = vk_format(format);
    assert_eq!(u32_at(bytes, 12), vk.value(), "{what}: vkFormat");
    let (_, type_size) = ktx2::dfd::Basic::from_format(vk).unwrap();
    assert_eq!(u32_at(bytes, 16), type_size, "{what}: typeSize");
    let expected_type_size = if format == OutputFormat::Rgba16Float {
        2
    } else {
        4
    };
    assert_eq!(type_size, expected_type_size);
    assert_eq!(
        (u32_at(bytes, 20), u32_at(bytes, 24), u32_at(bytes, 28)),
        (n0, n0, 0),
        "{what}: pixel width, height, depth"
    );
    assert_eq!(u32_at(bytes, 32), 0, "{what}: layerCount");
    assert_eq!(u32_at(bytes, 36), 6, "{what}: faceCount");
    assert_eq!(u32_at(bytes, 40) as usize, levels, "{what}: levelCount");
    assert!(levels <= (32 - n0.leading_zeros()) as usize);
    assert_eq!(u32_at(bytes, 44), 0, "{what}: supercompressionScheme");
}

/// Index: DFD right after the level index, KVD right after the DFD, no SGD. Returns where the
/// key/value data lies.
fn check_ktx2_index(
    bytes: &[u8],
    format: OutputFormat,
    levels: usize,
    what: &str,
) -> std::ops::Range<usize> {
    let (dfd_offset, dfd_length) = (u32_at(bytes, 48) as usize, u32_at(bytes, 52) as usize);
    let (kvd_offset, kvd_length) = (u32_at(bytes, 56) as usize, u32_at(bytes, 60) as usize);
    assert_eq!(
        (u64_at(bytes, 64), u64_at(bytes, 72)),
        (0, 0),
        "{what}: SGD"
    );
    assert_eq!(dfd_offset, 80 + 24 * levels, "{what}");
    assert_eq!(dfd_offset % 4, 0);
    assert_eq!(
        u32_at(bytes, dfd_offset) as usize,
        dfd_length,
        "{what}: dfdTotalSize"
    );
    // The DFD is exactly the one the ktx2 crate derives from the format.
    let (derived_dfd, _) = ktx2::dfd::Basic::from_format(vk_format(format)).unwrap();
    let derived = ktx2::dfd::Block::Basic(derived_dfd).to_vec();
    assert_eq!(
        &bytes[dfd_offset + 4..dfd_offset + dfd_length],
        &derived[..],
        "{what}: DFD"
    );
    assert_eq!(kvd_offset, dfd_offset + dfd_length, "{what}");
    assert_eq!((kvd_offset % 4, kvd_length % 4), (0, 0));
    kvd_offset..kvd_offset + kvd_length
}

/// Key/value data: each entry length-prefixed, NUL after the key, padded to 4, sorted by key
/// bytes, no key twice, KTXwriter present.
fn check_ktx2_key_values(bytes: &[u8], kvd: std::ops::Range<usize>, what: &str) {
    let mut at = kvd.start;
    let mut keys_seen: Vec<Vec<u8>> = Vec::new();
    while at < kvd.end {
        let length = u32_at(bytes, at) as usize;
        let entry = &bytes[at + 4..at + 4 + length];
        let nul = entry
            .iter()
            .position(|&b| b == 0)
            .expect("NUL after the key");
        keys_seen.push(entry[..nul].to_vec());
        let padded = (4 + length).next_multiple_of(4);
        assert!(bytes[at + 4 + length..at + padded].iter().all(|&b| b == 0));
        at += padded;
    }
    assert_eq!(at, kvd.end, "{what}: KVD length");
    let mut sorted = keys_seen.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(keys_seen, sorted, "{what}: keys sorted and unique");
    assert_eq!(
        keys_seen,
        [&b"KTXwriter"[..], b"a-key", b"cubefilter.plan"],
        "{what}"
    );
}

/// Level index: level 0 first in the index, data smallest level first, each level aligned to
/// lcm(texel size, 4), only zero padding between (from the end of the key/value data,
/// `kvd_end`), the file ends at level 0.
fn check_ktx2_levels(
    bytes: &[u8],
    cube: &Cubemap,
    format: OutputFormat,
    kvd_end: usize,
    what: &str,
) {
    let texel = format.texel_bytes();
    let alignment = texel.max(4); // lcm(texel, 4): texel sizes are 4, 8, 16
    let mut expected_offset = kvd_end.next_multiple_of(alignment);
    let mut previous_end = kvd_end;
    for k in (0..cube.levels.len()).rev() {
        let entry = 80 + 24 * k;
        let (offset, length, uncompressed) = (
            u64_at(bytes, entry) as usize,
            u64_at(bytes, entry + 8) as usize,
            u64_at(bytes, entry + 16) as usize,
        );
        let n = cube.levels[k].face_size as usize;
        assert_eq!(length, 6 * n * n * texel, "{what} level {k}: byteLength");
        assert_eq!(uncompressed, length, "{what} level {k}");
        assert_eq!(offset % alignment, 0, "{what} level {k}: alignment");
        assert_eq!(offset, expected_offset, "{what} level {k}: offset");
        assert!(bytes[previous_end..offset].iter().all(|&b| b == 0));
        previous_end = offset + length;
        expected_offset = previous_end.next_multiple_of(alignment);
    }
    assert_eq!(
        previous_end,
        bytes.len(),
        "{what}: the file ends with level 0"
    );
}

/// An independent reader sees the same, and the texels decode to what each encoder gives on
/// its own.
fn check_ktx2_reader(bytes: &[u8], cube: &Cubemap, format: OutputFormat, what: &str) {
    let reader = ktx2::Reader::new(bytes).unwrap();
    assert_eq!(reader.header().format, Some(vk_format(format)));
    assert!(reader.writer().unwrap().starts_with("cubefilter "));
    for (k, level) in reader.levels().enumerate() {
        let expected: Vec<[f32; 4]> = cube.levels[k]
            .texels
            .iter()
            .map(|t| match format {
                OutputFormat::Rgba32Float => *t,
                OutputFormat::Rgba16Float => t.map(|v| half::f16::from_f32(v).to_f32()),
                OutputFormat::Rgb9e5 => {
                    let [r, g, b] = decode_rgb9e5(encode_rgb9e5([t[0], t[1], t[2]]).0);
                    [r, g, b, 1.0]
                }
                OutputFormat::B10g11r11 => {
                    let [r, g, b] = decode_b10g11r11(encode_b10g11r11([t[0], t[1], t[2]]).0);
                    [r, g, b, 1.0]
                }
            })
            .collect();
        assert_eq!(
            decode_texels(level.data, format),
            expected,
            "{what} level {k}"
        );
    }
}

/// DDS as `ddsfile` reads it, plus the legacy cube flags checked on the raw header bytes
/// (loaders that read only those see a cube too).
#[test]
fn dds_reads_back_with_ddsfile_and_sets_the_legacy_cube_flags() {
    use ddsfile::{Caps, Caps2, D3D10ResourceDimension, Dds, DxgiFormat, MiscFlag};
    let expected_dxgi = [
        (
            OutputFormat::Rgba16Float,
            DxgiFormat::R16G16B16A16_Float,
            10,
        ),
        (OutputFormat::Rgba32Float, DxgiFormat::R32G32B32A32_Float, 2),
        (OutputFormat::Rgb9e5, DxgiFormat::R9G9B9E5_SharedExp, 67),
        (OutputFormat::B10g11r11, DxgiFormat::R11G11B10_Float, 26),
    ];
    let dir = scratch("dds");
    for (format, dxgi, dxgi_value) in expected_dxgi {
        for n0 in [8u32, 1] {
            let cube = chain(n0);
            let (bytes, _) = encode_dds(&cube, format).unwrap();
            let what = format!("{format:?} {n0}²");
            let levels = cube.levels.len();

            // Raw: magic, header size, caps2 = CUBEMAP | all six faces, DX10 header fields.
            assert_eq!(&bytes[..4], b"DDS ");
            assert_eq!(u32_at(&bytes, 4), 124);
            assert_eq!(u32_at(&bytes, 4 + 108), 0x200 | 0xfc00, "{what}: dwCaps2");
            assert_eq!(&bytes[4 + 72 + 8..4 + 72 + 12], b"DX10", "{what}: fourCC");
            assert_eq!(u32_at(&bytes, 128), dxgi_value, "{what}: dxgiFormat");
            assert_eq!(u32_at(&bytes, 132), 3, "{what}: resourceDimension 2D");
            assert_eq!(u32_at(&bytes, 136), 0x4, "{what}: miscFlag TEXTURECUBE");
            assert_eq!(
                u32_at(&bytes, 140),
                1,
                "{what}: arraySize (cubes, not faces)"
            );

            let dds = Dds::read(&bytes[..]).unwrap();
            assert_eq!(
                (dds.get_width(), dds.get_height(), dds.get_depth()),
                (n0, n0, 1)
            );
            assert_eq!(dds.get_num_mipmap_levels() as usize, levels, "{what}");
            assert_eq!(dds.get_dxgi_format(), Some(dxgi));
            assert!(dds
                .header
                .caps2
                .contains(Caps2::CUBEMAP | Caps2::CUBEMAP_ALLFACES));
            for face in [
                Caps2::CUBEMAP_POSITIVEX,
                Caps2::CUBEMAP_NEGATIVEX,
                Caps2::CUBEMAP_POSITIVEY,
                Caps2::CUBEMAP_NEGATIVEY,
                Caps2::CUBEMAP_POSITIVEZ,
                Caps2::CUBEMAP_NEGATIVEZ,
            ] {
                assert!(dds.header.caps2.contains(face), "{what}: {face:?}");
            }
            assert!(
                dds.header.caps.contains(Caps::TEXTURE | Caps::COMPLEX),
                "{what}"
            );
            assert_eq!(dds.header.caps.contains(Caps::MIPMAP), levels > 1, "{what}");
            assert_eq!(dds.header.pitch, Some(n0 * format.texel_bytes() as u32));
            let h10 = dds.header10.as_ref().unwrap();
            assert!(h10.misc_flag.contains(MiscFlag::TEXTURECUBE));
            assert_eq!(h10.array_size, 1);
            assert_eq!(h10.resource_dimension, D3D10ResourceDimension::Texture2D);
            assert_eq!(dds.get_num_array_layers(), 6);

            // Face f's data is its whole chain, largest level first.
            for face in 0..6 {
                let data = dds.get_data(face as u32).unwrap();
                let mut at = 0;
                for (k, level) in cube.levels.iter().enumerate() {
                    let len = level.face(face).len() * format.texel_bytes();
                    let got = decode_texels(&data[at..at + len], format);
                    let want = decode_texels(&encode_one(level.face(face), format), format);
                    assert_eq!(got, want, "{what} face {face} level {k}");
                    at += len;
                }
                assert_eq!(at, data.len());
            }

            // And our reader takes level 0 back.
            let path = dir.join(format!("{}-{n0}.dds", format.name()));
            std::fs::write(&path, &bytes).unwrap();
            let back = read_dds_cube(&path).unwrap();
            let want = decode_texels(&encode_one(&cube.levels[0].texels, format), format);
            assert_eq!(back.texels, want, "{what}");
        }
    }
}

/// Texels through the library's encoder for `format`, via an in-memory one-level KTX2.
fn encode_one(texels: &[[f32; 4]], format: OutputFormat) -> Vec<u8> {
    let mut out = Vec::new();
    for t in texels {
        match format {
            OutputFormat::Rgba32Float => t.iter().for_each(|v| out.extend(v.to_le_bytes())),
            OutputFormat::Rgba16Float => t
                .iter()
                .for_each(|v| out.extend(half::f16::from_f32(*v).to_le_bytes())),
            OutputFormat::Rgb9e5 => out.extend(encode_rgb9e5([t[0], t[1], t[2]]).0.to_le_bytes()),
            OutputFormat::B10g11r11 => {
                out.extend(encode_b10g11r11([t[0], t[1], t[2]]).0.to_le_bytes())
            }
        }
    }
    out
}

#[test]
fn ktx2_cubes_read_back_in_every_format() {
    let dir = scratch("ktx2-read");
    for format in OutputFormat::ALL {
        let cube = chain(4);
        let path = dir.join(format!("{}.ktx2", format.name()));
        std::fs::write(&path, encode_ktx2(&cube, format, &[]).unwrap().0).unwrap();
        let back = read_ktx2_cube(&path).unwrap();
        assert_eq!(back.face_size, 4);
        let want = decode_texels(&encode_one(&cube.levels[0].texels, format), format);
        assert_eq!(back.texels, want, "{format:?}");
    }
}

#[test]
fn every_encoder_clamps_at_its_ceiling_and_counts() {
    let mut level = CubeLevel::filled(2, [1.0, 1.0, 1.0, 1.0]);
    level.set(0, 0, 0, [1e5, 65505.0, 65504.0, 1.0]);
    level.set(3, 1, 1, [65409.0, 65025.0, 64513.0, 1.0]);
    level.set(5, 1, 0, [f32::INFINITY, 0.0, 1e30, 1.0]);
    let cube = Cubemap {
        levels: vec![level, CubeLevel::filled(1, [7e4, 0.0, 0.0, 1.0])],
    };
    // Per format: channels past its ceiling (65504 | 65408 | 65024, 65024, 64512), summed over
    // the three texels set above in order (a 0 included) and the six R values of the 1² level.
    // The counts are spelled per texel, zeros included, to be read against the texels above.
    #[allow(clippy::identity_op)]
    for (format, clamped) in [
        (OutputFormat::Rgba32Float, 0),
        (OutputFormat::Rgba16Float, 2 + 0 + 2 + 6),
        (OutputFormat::Rgb9e5, 3 + 1 + 2 + 6),
        (OutputFormat::B10g11r11, 3 + 3 + 2 + 6),
    ] {
        let (_, ktx) = encode_ktx2(&cube, format, &[]).unwrap();
        let (_, dds) = encode_dds(&cube, format).unwrap();
        assert_eq!((ktx.clamped, dds.clamped), (clamped, clamped), "{format:?}");
    }
}

/// The report of a bake says what encoding clamped: a constant 10⁶ environment is past every
/// packed and half-float ceiling in each of R, G, B of every texel of every level.
#[test]
fn clamped_values_are_reported_in_the_json_report() {
    let dir = scratch("report-clamped");
    let input = dir.join("bright.exr");
    write_exr(&input, &Image::filled(16, 12, [1e6, 1e6, 1e6, 1.0])).unwrap();
    let texels: u64 = 6 * (16 + 4 + 1); // a 4² cross: levels 4, 2, 1
    for (name, ext, ceiling) in [
        ("rgb9e5", "ktx2", 65408.0),
        ("rg11b10f", "dds", 65024.0),
        ("rgba16f", "ktx2", 65504.0),
    ] {
        let out = dir.join(format!("{name}.{ext}"));
        let run = run_ok(
            cubefilter()
                .args(["bake", "--format", name, "-o"])
                .arg(&out)
                .arg(&input),
        );
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(stderr.contains("ceiling were clamped"), "{name}: {stderr}");
        let report: serde_json::Value = serde_json::from_slice(
            &std::fs::read(dir.join(format!("{name}.{ext}.report.json"))).unwrap(),
        )
        .unwrap();
        assert_eq!(report["format"], name);
        assert_eq!(report["clamped_on_encode"], 3 * texels, "{name}");
        assert_eq!(report["encode"]["clamped"], 3 * texels, "{name}");
        assert_eq!(report["encode"]["container"], ext);
        assert_eq!(report["encode"]["ceiling"][0], ceiling, "{name}");
        assert_eq!(report["input"]["layout"], "horizontal-cross");
    }
}
