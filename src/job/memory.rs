//! Host memory a bake needs, planned from the input's header and the plan before anything is
//! read, and checked against what this process may use: a bake that cannot fit is refused at
//! once with the `--size` that fits, instead of being killed after minutes of work.

use super::input::InputShape;
use crate::geometry::cube::FACES;
use crate::plan::{Plan, Settings};
use crate::{Error, Result};

/// Where a bake runs, as far as its host memory goes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Runs {
    /// On the f64 reference, in host memory.
    pub reference: bool,
    /// On a device whose buffers are host memory (a CPU adapter such as lavapipe).
    pub device_in_host: bool,
}

impl Runs {
    /// Where `executor` runs.
    pub fn on(executor: &dyn crate::exec::Executor) -> Runs {
        Runs {
            reference: executor.runs_on_cpu(),
            device_in_host: executor.device_memory_is_host(),
        }
    }
}

/// Host memory of a bake, bytes, an upper bound of what is alive at the peak.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HostMemory {
    /// What loading the input holds at its peak: the decoded image (RGBA f32; a lat-long map
    /// at the resolution it is halved to as it is read, plus the decoder's own RGB copy for
    /// Radiance files). It is gone before the levels exist.
    pub input_bytes: u64,
    /// The cube, its output levels and their encoded copy.
    pub cube_bytes: u64,
    /// What the f64 reference adds (its normalizer tables and working copies); 0 on the GPU.
    pub reference_bytes: u64,
    /// The device's buffers (`gpu::MemoryPlan`) where they live in host memory, as on a CPU
    /// adapter such as lavapipe; 0 elsewhere.
    pub device_bytes: u64,
}

/// What `geometry::cube::face_solid_angles` keeps of a bake of base size `n`, at most.
fn kept_tables(n: u32) -> u64 {
    (8 * (n as u64).pow(2) * 4 / 3).min(crate::geometry::cube::SOLID_ANGLE_CACHE_BYTES as u64)
}

fn cube_bytes(n: u32) -> u64 {
    16 * FACES as u64 * (n as u64).pow(2)
}

impl HostMemory {
    /// The memory of baking `input` with `plan` where `runs` says.
    pub fn new(input: &InputShape, plan: &Plan, runs: Runs) -> HostMemory {
        let Runs {
            reference,
            device_in_host,
        } = runs;
        let pixels = input.width as u64 * input.height as u64;
        let base = cube_bytes(plan.base_size);
        let levels: u64 = plan.levels.iter().map(|l| cube_bytes(l.face_size)).sum();
        let input_bytes = if input.layout == "latlong" {
            // io::read_latlong_cube streams OpenEXR maps a band of rows at a time.
            crate::io::latlong_input_bytes(input.kind, input.width, input.height, input.face_size)
        } else {
            16 * pixels
        };
        HostMemory {
            input_bytes,
            // The base, the levels, and their encoded bytes (at most as large), and the
            // solid-angle tables kept (8 bytes a texel of a face, the smaller sizes a third more).
            cube_bytes: base + 2 * levels + kept_tables(plan.base_size),
            // Tables (32 bytes a texel, twice a level's 16), the base's upload and weighted
            // copies.
            reference_bytes: if reference { 4 * base } else { 0 },
            device_bytes: if device_in_host && !reference {
                crate::gpu::MemoryPlan::new(plan).peak_bytes
            } else {
                0
            },
        }
    }

    /// Everything together: an upper bound, since the input is dropped once the base level is
    /// made, before the other levels exist.
    pub fn total(&self) -> u64 {
        self.input_bytes + self.cube_bytes + self.reference_bytes + self.device_bytes
    }
}

impl std::fmt::Display for HostMemory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        write!(
            f,
            "host memory: {:.2} GiB at the peak (input {:.2}, cube and levels {:.2}, reference {:.2}, device buffers {:.2})",
            gib(self.total()),
            gib(self.input_bytes),
            gib(self.cube_bytes),
            gib(self.reference_bytes),
            gib(self.device_bytes)
        )
    }
}

/// What this process may allocate: the smaller of the memory available (`MemAvailable` in
/// /proc/meminfo) and its address-space limit (`ulimit -v`); `None` where neither is known.
pub fn available_bytes() -> Option<u64> {
    let field = |text: &str, key: &str| -> Option<u64> {
        text.lines()
            .find(|l| l.starts_with(key))
            .and_then(|l| l.split_whitespace().find_map(|w| w.parse::<u64>().ok()))
    };
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok();
    let available = meminfo
        .as_deref()
        .and_then(|m| field(m, "MemAvailable:"))
        .map(|kib| kib * 1024);
    let limits = std::fs::read_to_string("/proc/self/limits").ok();
    let address_space = limits
        .as_deref()
        .and_then(|l| field(l, "Max address space"));
    match (available, address_space) {
        (Some(a), Some(l)) => Some(a.min(l)),
        (a, l) => a.or(l),
    }
}

/// The peak resident memory of this process so far (`VmHWM` in /proc/self/status), bytes;
/// `None` where the system does not say (not Linux).
pub fn peak_host_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Starts [`peak_host_bytes`] again from the process's present resident memory (writes 5 to
/// /proc/self/clear_refs, Linux 4.0 on), so that a measurement of several bakes in one process
/// gives each its own peak. Whether it could.
pub fn reset_peak_host() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// The memory a bake took, as its report gives it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct MemoryReport {
    /// The process's peak resident memory when the report was written (`VmHWM`; on lavapipe
    /// it includes the device's buffers, which live in host memory).
    pub host_peak_bytes: Option<u64>,
    /// The process's peak resident memory when the input had been loaded and made a cube,
    /// before the bake: what reading, decoding and resampling took (a lat-long map is
    /// streamed, so that this stays near the cube's size, see
    /// [`read_latlong_cube`](crate::io::read_latlong_cube)).
    pub load_host_peak_bytes: Option<u64>,
    /// The most device memory the bake's buffers and textures held at any pass (where the
    /// backend reports it): what `device_planned_bytes` bounds.
    pub device_peak_bytes: Option<u64>,
    /// The most device memory the allocator's blocks reserved at any pass, used or not (on
    /// lavapipe at least 64 MiB however small the bake).
    pub device_reserved_peak_bytes: Option<u64>,
    /// The device memory planned for the bake before it ran (`gpu::MemoryPlan`, an upper
    /// bound); `None` on the CPU.
    pub device_planned_bytes: Option<u64>,
}

impl MemoryReport {
    /// What `executor` reports after baking `plan`, whose input was loaded when the host
    /// peak was `load_host_peak_bytes`.
    pub fn measure(
        executor: &dyn crate::exec::Executor,
        plan: &Plan,
        load_host_peak_bytes: Option<u64>,
    ) -> MemoryReport {
        MemoryReport {
            host_peak_bytes: peak_host_bytes(),
            load_host_peak_bytes,
            device_peak_bytes: executor.device_memory_peak(),
            device_reserved_peak_bytes: executor.device_memory_reserved_peak(),
            device_planned_bytes: (!executor.runs_on_cpu())
                .then(|| crate::gpu::MemoryPlan::new(plan).peak_bytes),
        }
    }
}

impl std::fmt::Display for MemoryReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let gib = |b: Option<u64>| match b {
            Some(b) => format!("{:.2} GiB", b as f64 / (1u64 << 30) as f64),
            None => "not reported".into(),
        };
        write!(
            f,
            "memory: host peak {} ({} when the input was loaded), device peak {} (planned at most {}; {} reserved by the allocator)",
            gib(self.host_peak_bytes),
            gib(self.load_host_peak_bytes),
            gib(self.device_peak_bytes),
            gib(self.device_planned_bytes),
            gib(self.device_reserved_peak_bytes)
        )
    }
}

/// Refuses a bake whose [`HostMemory`] exceeds `available` bytes, naming the largest
/// power-of-two `--size` that fits where a smaller size would.
pub fn check_host_memory(
    input: &InputShape,
    plan: &Plan,
    settings: &Settings,
    runs: Runs,
    available: u64,
) -> Result<()> {
    let need = HostMemory::new(input, plan, runs);
    if need.total() <= available {
        return Ok(());
    }
    let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
    let fits = (0..plan.base_size.max(1).ilog2() + 1)
        .map(|k| 1u32 << k)
        .rev()
        .find(|&n| {
            let shrunk = InputShape {
                face_size: n,
                ..input.clone()
            };
            Plan::new(n, settings)
                .is_ok_and(|p| HostMemory::new(&shrunk, &p, runs).total() <= available)
        });
    let hint = match (input.layout, fits) {
        ("latlong", Some(n)) => format!("use --size {n} or less"),
        _ => "free memory or use a smaller input".into(),
    };
    Err(Error::Settings(format!(
        "this bake needs about {:.1} GiB of host memory ({need}) but {:.1} GiB is available: {hint}",
        gib(need.total()),
        gib(available)
    )))
}

/// Everything a bake of `input` can be refused for before a pixel is read: its header (and
/// the load options), the plan, the plan's device memory on `executor`, and the host memory
/// of the whole job. Returns what the header says. Every way into a file bake calls this
/// before loading (the CLI for each input, [`bake_file`](super::bake_file)).
pub fn preflight(
    input: &std::path::Path,
    load: &super::LoadOptions,
    settings: &Settings,
    executor: &dyn crate::exec::Executor,
) -> Result<InputShape> {
    let shape = super::input::probe_input(input, load)?;
    let plan = Plan::new(shape.face_size, settings)?;
    executor.check_plan(&plan)?;
    if let Some(available) = available_bytes() {
        check_host_memory(&shape, &plan, settings, Runs::on(executor), available)?;
    }
    Ok(shape)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peak_host_bytes_covers_what_was_touched() {
        let Some(before) = peak_host_bytes() else {
            eprintln!("no /proc/self/status here: nothing to check");
            return;
        };
        let touched = vec![1u8; 64 << 20];
        let after = peak_host_bytes().expect("read once, read again");
        assert!(
            after >= before && after >= touched.len() as u64,
            "{before} → {after}"
        );
        assert_eq!(touched.iter().map(|&b| b as u64).sum::<u64>(), 64 << 20);
    }

    #[test]
    fn a_large_latlong_input_counts_only_what_its_reader_holds() {
        let shape = |face_size, kind| InputShape {
            kind,
            width: 16384,
            height: 8192,
            layout: "latlong",
            face_size,
        };
        let settings = Settings::default();
        let input = |n, kind| {
            let plan = Plan::new(n, &settings).unwrap();
            HostMemory::new(&shape(n, kind), &plan, Runs::default()).input_bytes
        };
        let full = 16 * 16384 * 8192u64;
        // OpenEXR is streamed: two bands (a quarter of the cube each, at least 64 MiB) and
        // two chunks of 256 rows, or the halved map where that is less.
        let chunks = 2 * 256 * 16 * 16384;
        let cube = |n: u64| 16 * 6 * n * n;
        assert_eq!(input(4096, "exr"), cube(4096) / 2 + chunks);
        assert_eq!(input(2048, "exr"), cube(2048) / 2 + chunks);
        assert_eq!(input(1024, "exr"), 2 * (64 << 20) + chunks);
        assert!(input(1024, "exr") < full / 4);
        assert_eq!(input(256, "exr"), full / 64);
        // Radiance maps are read whole, with the decoder's RGB copy.
        assert_eq!(input(1024, "hdr"), full / 4 + 12 * 16384 * 8192);
    }

    #[test]
    fn a_cpu_adapters_buffers_count_as_host_memory() {
        let input = InputShape {
            kind: "exr",
            width: 8192,
            height: 4096,
            layout: "latlong",
            face_size: 2048,
        };
        let settings = Settings::ggx();
        let plan = Plan::new(2048, &settings).unwrap();
        let gpu = HostMemory::new(&input, &plan, Runs::default());
        let lavapipe = Runs {
            reference: false,
            device_in_host: true,
        };
        let cpu_adapter = HostMemory::new(&input, &plan, lavapipe);
        let device = crate::gpu::MemoryPlan::new(&plan).peak_bytes;
        assert_eq!(gpu.device_bytes, 0);
        assert_eq!(cpu_adapter.total(), gpu.total() + device);
        // Memory enough for the bake on a discrete GPU is not enough on lavapipe, and the
        // message names a size that fits there.
        let available = gpu.total() + device / 2;
        assert!(check_host_memory(&input, &plan, &settings, Runs::default(), available).is_ok());
        let err = check_host_memory(&input, &plan, &settings, lavapipe, available)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("use --size 1024 or less") && err.contains("device buffers"),
            "{err}"
        );
    }
}
