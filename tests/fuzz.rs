//! A deterministic mutation fuzzer over the readers, through the command line (issue 13).
//!
//! Small valid inputs of every kind cubefilter reads (OpenEXR and Radiance lat-long maps of
//! 16×8; KTX2 and DDS cubes of 4² in two formats each) are made here with `cubefilter::io`'s
//! writers, then mutated by a seeded xorshift generator: bit flips, bytes set to 0x00, 0xFF
//! or noise, truncations, duplicated or removed ranges, and header fields overwritten with
//! huge or boundary values. Each mutant is baked (`bake IN [--size 8] --backend cpu -o
//! OUT/sky.exr`) and must end cleanly:
//!
//! - exit status 0 or 1: never a signal (an abort, a stack overflow), never a panic;
//! - within `CASE_TIMEOUT` (a hang is a failure of the test);
//! - on failure, nothing left in the output folder: no output, no `.*.tmp` file;
//! - on success, an output that reads back with only finite values, and no temporary file.
//!
//! A failing case names its seed and mutations; its input is kept under the scratch folder.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use common::{files_in, scratch};
use cubefilter::io::OutputFormat;
use cubefilter::io::{encode_dds, encode_ktx2, read_exr_levels, write_exr, write_hdr, Image};
use cubefilter::{CubeLevel, Cubemap};

/// Mutants of each base file; `CUBEFILTER_FUZZ_CASES` sets another count for a longer hunt.
fn cases_per_base() -> u64 {
    std::env::var("CUBEFILTER_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(50)
}

/// A run that takes longer than this is a hang.
const CASE_TIMEOUT: Duration = Duration::from_secs(20);

/// Bakes run at once (each is mostly process start and file work).
const THREADS: usize = 4;

/// Marsaglia's xorshift64*: small, deterministic, good enough to pick mutations.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in `0..n` (`n` > 0).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

/// A valid input to mutate: its file name (the extension says its kind) and its bytes.
struct Base {
    name: &'static str,
    bytes: Vec<u8>,
    latlong: bool,
}

fn map16x8() -> Image {
    let mut image = Image::new(16, 8);
    for y in 0..8 {
        for x in 0..16 {
            image.set(x, y, [0.5 + x as f32, 0.25 + y as f32 * 3.0, 1.5, 1.0]);
        }
    }
    image
}

fn cube4() -> Cubemap {
    Cubemap {
        levels: [4u32, 2, 1]
            .iter()
            .map(|&n| {
                CubeLevel::from_fn(n, |f, x, y| {
                    [f as f32 + 0.5, x as f32 * 2.0 + 0.1, y as f32 + 0.3, 1.0]
                })
            })
            .collect(),
    }
}

fn bases(dir: &Path) -> Vec<Base> {
    let file = |name: &str, write: &dyn Fn(&Path)| {
        let path = dir.join(name);
        write(&path);
        std::fs::read(path).unwrap()
    };
    let exr = file("base.exr", &|p| write_exr(p, &map16x8()).unwrap());
    let hdr = file("base.hdr", &|p| write_hdr(p, &map16x8()).unwrap());
    let ktx = |f| encode_ktx2(&cube4(), f, &[]).unwrap().0;
    let dds = |f| encode_dds(&cube4(), f).unwrap().0;
    vec![
        Base {
            name: "in.exr",
            bytes: exr,
            latlong: true,
        },
        Base {
            name: "in.hdr",
            bytes: hdr,
            latlong: true,
        },
        Base {
            name: "in.ktx2",
            bytes: ktx(OutputFormat::Rgba16Float),
            latlong: false,
        },
        Base {
            name: "in.ktx2",
            bytes: ktx(OutputFormat::Rgb9e5),
            latlong: false,
        },
        Base {
            name: "in.dds",
            bytes: dds(OutputFormat::Rgba32Float),
            latlong: false,
        },
        Base {
            name: "in.dds",
            bytes: dds(OutputFormat::B10g11r11),
            latlong: false,
        },
    ]
}

/// Applies 1 to 3 random mutations to `bytes`; returns what they were.
fn mutate(bytes: &mut Vec<u8>, rng: &mut Rng) -> Vec<String> {
    const FIELDS: [u32; 8] = [0, 1, 2, 0xFFFF_FFFF, 0x7FFF_FFFF, 0x8000_0000, 0x1_0000, 17];
    let mut done = vec![];
    for _ in 0..1 + rng.below(3) {
        if bytes.is_empty() {
            break;
        }
        let len = bytes.len();
        let at = rng.below(len);
        // Half the mutations land in the first 160 bytes, where the headers are.
        let head = rng.below(len.min(160));
        match rng.below(7) {
            0 => {
                let bit = rng.below(8);
                bytes[head] ^= 1 << bit;
                done.push(format!("flip bit {bit} of byte {head}"));
            }
            1 => {
                let v = [0x00, 0xFF, rng.next() as u8][rng.below(3)];
                bytes[at] = v;
                done.push(format!("byte {at} = {v:#04x}"));
            }
            2 => {
                let v = [0x00, 0xFF, rng.next() as u8][rng.below(3)];
                bytes[head] = v;
                done.push(format!("byte {head} = {v:#04x}"));
            }
            3 => {
                bytes.truncate(at);
                done.push(format!("truncate to {at}"));
            }
            4 => {
                let end = (at + 1 + rng.below(64)).min(len);
                let copy = bytes[at..end].to_vec();
                let to = rng.below(len + 1);
                bytes.splice(to..to, copy);
                done.push(format!("copy {at}..{end} to {to}"));
            }
            5 => {
                let end = (at + 1 + rng.below(64)).min(len);
                bytes.drain(at..end);
                done.push(format!("remove {at}..{end}"));
            }
            _ => {
                let at = head & !3;
                let v = if rng.below(4) == 0 {
                    rng.next() as u32
                } else {
                    FIELDS[rng.below(8)]
                };
                let end = (at + 4).min(len);
                bytes[at..end].copy_from_slice(&v.to_le_bytes()[..end - at]);
                done.push(format!("u32 at {at} = {v:#x}"));
            }
        }
    }
    done
}

/// Runs `command`, killing it after `CASE_TIMEOUT`; its exit code (`None`: a signal), stderr,
/// and whether it was killed.
fn run_bounded(command: &mut Command) -> (Option<i32>, String, bool) {
    let mut child = command
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start cubefilter");
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = std::io::Read::read_to_string(&mut stderr, &mut text);
        text
    });
    let start = Instant::now();
    let (status, killed) = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break (status, false);
        }
        if start.elapsed() > CASE_TIMEOUT {
            let _ = child.kill();
            break (child.wait().unwrap(), true);
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    (status.code(), reader.join().unwrap(), killed)
}

/// Bakes one mutant in `dir`; `Err` says what went wrong.
fn check_case(dir: &Path, base: &Base, bytes: &[u8]) -> Result<&'static str, String> {
    let input = dir.join(base.name);
    std::fs::write(&input, bytes).unwrap();
    let out = dir.join("out");
    let output = out.join("sky.exr");
    let mut command = Command::new(env!("CARGO_BIN_EXE_cubefilter"));
    command.arg("bake").arg(&input);
    if base.latlong {
        command.args(["--size", "8"]);
    }
    command.args(["--backend", "cpu", "-o"]).arg(&output);
    let (code, stderr, killed) = run_bounded(&mut command);
    if killed {
        return Err(format!("still running after {CASE_TIMEOUT:?}"));
    }
    if stderr.contains("panicked") {
        return Err(format!("panicked: {stderr}"));
    }
    let left = files_in(&out);
    let temporary = left
        .iter()
        .any(|n| n.starts_with('.') && n.ends_with(".tmp"));
    match code {
        Some(1) if left.is_empty() => Ok("refused"),
        Some(1) => Err(format!("failed but left {left:?}: {stderr}")),
        Some(0) if temporary => Err(format!("succeeded but left {left:?}")),
        Some(0) => {
            let levels = read_exr_levels(&output).map_err(|e| format!("output unreadable: {e}"))?;
            let bad = levels
                .iter()
                .flat_map(|l| &l.pixels)
                .flatten()
                .filter(|v| !v.is_finite())
                .count();
            match bad {
                0 => Ok("baked"),
                _ => Err(format!("succeeded with {bad} non-finite output values")),
            }
        }
        other => Err(format!("exit status {other:?} (None: a signal): {stderr}")),
    }
}

#[test]
fn mutated_inputs_fail_cleanly_or_bake_finite_maps() {
    let root = scratch("mutants");
    let bases = bases(&root);
    let per_base = cases_per_base();
    let cases: Vec<(usize, u64)> = (0..bases.len())
        .flat_map(|b| (0..per_base).map(move |i| (b, b as u64 * 1_000_000 + i)))
        .collect();
    let next = AtomicUsize::new(0);
    let problems = Mutex::new(Vec::new());
    let tally = Mutex::new(std::collections::BTreeMap::<&str, usize>::new());
    let start = Instant::now();
    std::thread::scope(|scope| {
        for _ in 0..THREADS {
            scope.spawn(|| {
                while let Some(&(b, seed)) = cases.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let base = &bases[b];
                    let mut bytes = base.bytes.clone();
                    let mutations = mutate(&mut bytes, &mut Rng::new(seed));
                    let dir: PathBuf = root.join(format!("{seed}"));
                    std::fs::create_dir_all(&dir).unwrap();
                    match check_case(&dir, base, &bytes) {
                        Ok(what) => {
                            *tally.lock().unwrap().entry(what).or_default() += 1;
                            let _ = std::fs::remove_dir_all(&dir);
                        }
                        Err(e) => problems.lock().unwrap().push(format!(
                            "seed {seed} ({}; {mutations:?}, kept in {}): {e}",
                            base.name,
                            dir.display()
                        )),
                    }
                }
            });
        }
    });
    let problems = problems.into_inner().unwrap();
    eprintln!(
        "{} mutants in {:.1} s: {:?}, {} problem(s)",
        cases.len(),
        start.elapsed().as_secs_f64(),
        tally.into_inner().unwrap(),
        problems.len()
    );
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The unmutated bases bake: the fuzzer starts from files the readers accept.
#[test]
fn the_bases_bake() {
    let root = scratch("bases");
    for (i, base) in bases(&root).iter().enumerate() {
        let dir = root.join(format!("{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(
            check_case(&dir, base, &base.bytes),
            Ok("baked"),
            "{}",
            base.name
        );
    }
}

/// A DDS mip count of 0xFFFFFFFF is refused from the header, at once (it once took 3.7 s of
/// summing level sizes before the truncation check refused it).
#[test]
fn a_huge_dds_mip_count_is_refused_at_once() {
    let dir = scratch("mips");
    let mut bytes = encode_dds(&cube4(), OutputFormat::Rgba16Float).unwrap().0;
    bytes[28..32].copy_from_slice(&u32::MAX.to_le_bytes());
    let base = Base {
        name: "mips.dds",
        bytes,
        latlong: false,
    };
    let start = Instant::now();
    assert_eq!(check_case(&dir, &base, &base.bytes), Ok("refused"));
    let took = start.elapsed();
    assert!(took < Duration::from_secs(1), "took {took:?}");
}
