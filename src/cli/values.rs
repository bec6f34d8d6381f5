//! The command line's value types: clap enums that mirror the library's, one `From` each, so
//! that clap stays out of the library (its types carry no CLI derive).

use cubefilter::io::{LatLongConvention, Layout, OutputFormat};
use cubefilter::job::{Backend, Container};
use cubefilter::plan::{FixupMode, Kernel, Lighting, RoughnessMapping, SourcePolicy};

/// The name the command line accepts for `value` (what `--help` lists), for messages.
pub fn value_name<T: clap::ValueEnum>(value: T) -> String {
    value
        .to_possible_value()
        .map_or_else(String::new, |v| v.get_name().to_string())
}

/// A clap enum for a library enum with the same variants, and its conversion.
macro_rules! mirror {
    ($(#[$meta:meta])* $name:ident => $lib:ident { $($(#[$vmeta:meta])* $variant:ident),* $(,)? }) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
        pub enum $name {
            $($(#[$vmeta])* $variant),*
        }

        impl From<$name> for $lib {
            fn from(v: $name) -> $lib {
                match v {
                    $($name::$variant => $lib::$variant),*
                }
            }
        }
    };
}

mirror! {
    /// Angular fall-off of the filter kernel (CubeMapGen's filter types).
    KernelArg => Kernel {
        /// Uniform weight inside the cone.
        Disc,
        /// Weight falls linearly with angle, from 1 at the centre to 0 at the rim: 1 − θ/θmax.
        Cone,
        /// Weight cos θ (CubeMapGen's "cosine": the dot product, clamped at 0).
        Cosine,
        /// Angular Gaussian exp(−θ²/2σ²) with σ = θmax/3 (three deviations at the rim).
        Gaussian,
        /// Phong lobe cosⁿθ, cut off where it falls below ε (cmft's radiance filter).
        CosinePower,
        /// GGX specular lobe with n = v = r, weighted by N·L, cut off where it falls below ε of
        /// its peak (the `ggx` preset).
        Ggx,
    }
}

mirror! {
    /// How cmft turns a gloss value's specular power into the lobe it filters with.
    LightingArg => Lighting {
        /// n
        Phong,
        /// n + 1 (Phong lobe times the cosine term)
        PhongBrdf,
        /// n / 4 (Blinn half-vector lobe approximated around the reflection vector)
        Blinn,
        /// n / 4 + 1
        BlinnBrdf,
    }
}

mirror! {
    /// How the `ggx` preset spreads perceptual roughness over the levels.
    RoughnessMappingArg => RoughnessMapping {
        /// r = m/(M−1); a shader reads level r·(M−1) (glTF-IBL-Sampler, Bevy, three.js-style).
        Linear,
        /// r = 1 − √(1 − m/(M−1)); a shader reads level (M−1)·r·(2 − r) (Filament's cmgen).
        Filament,
    }
}

mirror! {
    /// How a level's cube edges are made seamless for samplers that cannot filter across faces.
    FixupArg => FixupMode {
        /// Leave edges as filtered: right for seamless cube samplers (Vulkan, D3D11+, Metal, WebGPU).
        None,
        /// Average edge pairs, pull inner texels by the edge's change, linear fall-off.
        PullLinear,
        /// Average edge pairs, pull inner texels by the edge's change, Hermite fall-off (CubeMapGen's default).
        PullHermite,
        /// Average edge pairs, blend inner texels toward the edge average, linear fall-off.
        AverageLinear,
        /// Average edge pairs, blend inner texels toward the edge average, Hermite fall-off.
        AverageHermite,
        /// Filter for warped directions (NVTT / ModifiedCubeMapGen): s' = a·s³ + s.
        Warp,
        /// Filter for stretched directions: edge texel centres on the edge, s = 2i/(N−1) − 1.
        Stretch,
    }
}

mirror! {
    /// Where the levels of a plan gather from (the speed / accuracy trade).
    SourceArg => SourcePolicy {
        /// Every level from the full-resolution base: the reference quality.
        Exact,
        /// Every level from the previous, fixed-up level (CubeMapGen).
        Chain,
        /// Every level from a solid-angle-weighted 2×2 reduction of the base, just fine enough
        /// that the kernel spans `--min-kernel-texels` texels: bounded cost per output texel.
        Pyramid,
    }
}

mirror! {
    /// How the six directions of the environment are laid out in one image.
    LayoutArg => Layout {
        /// Equirectangular, 2:1 (see `--latlong-convention`).
        #[value(name = "latlong", alias = "equirect")]
        LatLong,
        /// Horizontal cross, 4:3: +Y above +Z, row −X +Z +X −Z, −Y below +Z.
        #[value(name = "horizontal-cross", aliases = ["cross", "hcross"])]
        HorizontalCross,
        /// Vertical cross, 3:4: as the horizontal cross, with −Z below −Y rotated 180°.
        #[value(name = "vertical-cross", alias = "vcross")]
        VerticalCross,
        /// Horizontal strip, 6:1: +X −X +Y −Y +Z −Z left to right.
        #[value(name = "horizontal-strip", aliases = ["strip", "hstrip"])]
        HorizontalStrip,
        /// Vertical strip, 1:6: +X −X +Y −Y +Z −Z top to bottom.
        #[value(name = "vertical-strip", alias = "vstrip")]
        VerticalStrip,
    }
}

mirror! {
    /// Longitude origin of lat-long maps (all keep +Y up, v = 0 the top row).
    LatLongArg => LatLongConvention {
        /// glTF-IBL-Sampler and three.js: u = ½ + atan2(z, x)/2π; u = 0 is −X, the centre +X.
        #[value(name = "gltf", aliases = ["threejs", "u0-neg-x"])]
        Gltf,
        /// u = 0 is −Z, the centre +Z.
        #[value(name = "u0-neg-z")]
        U0NegZ,
        /// u = 0 is +X, the centre −X: the plain spherical longitude.
        #[value(name = "u0-pos-x")]
        U0PosX,
        /// u = 0 is +Z, the centre −Z.
        #[value(name = "u0-pos-z")]
        U0PosZ,
    }
}

mirror! {
    /// The container of a written cube.
    ContainerArg => Container {
        /// KTX2 cube map, full mip chain, in `--format`.
        Ktx2,
        /// DDS cube map with the DX10 header, full mip chain, in `--format`.
        Dds,
        /// Multi-part OpenEXR, one RGBA f32 part per level, in `--out-layout`.
        Exr,
    }
}

mirror! {
    /// Which executor runs the plan.
    BackendArg => Backend {
        /// The GPU if an adapter exists, else the CPU reference with a warning.
        Auto,
        /// The GPU; an error if no adapter exists.
        Gpu,
        /// The f64 CPU reference.
        Cpu,
    }
}

/// Texel format of KTX2 and DDS outputs (each encoding's ceiling in brackets; values past it
/// are clamped and counted in the report).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FormatArg {
    /// RGBA 16-bit float, 8 bytes a texel [±65504].
    Rgba16f,
    /// RGBA 32-bit float, 16 bytes a texel, exact.
    Rgba32f,
    /// Shared-exponent RGB9E5 (E5B9G9R9_UFLOAT_PACK32 / R9G9B9E5_SHAREDEXP), 4 bytes, no alpha [65408].
    Rgb9e5,
    /// Packed floats B10G11R11_UFLOAT_PACK32 / R11G11B10_FLOAT, 4 bytes, no alpha [R, G 65024; B 64512].
    Rg11b10f,
}

impl From<FormatArg> for OutputFormat {
    fn from(f: FormatArg) -> OutputFormat {
        match f {
            FormatArg::Rgba16f => OutputFormat::Rgba16Float,
            FormatArg::Rgba32f => OutputFormat::Rgba32Float,
            FormatArg::Rgb9e5 => OutputFormat::Rgb9e5,
            FormatArg::Rg11b10f => OutputFormat::B10g11r11,
        }
    }
}

/// The GPU gather's schedules (`gpu::Schedule`).
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ScheduleArg {
    /// One invocation per output texel.
    Texel,
    /// One invocation per 2×2 block of output texels, one walk and its loads shared.
    Quad,
    /// Eight invocations share one output texel's walk.
    Wide,
    /// Eight invocations share one 2×2 block's walk.
    WideQuad,
}

impl From<ScheduleArg> for cubefilter::gpu::Schedule {
    fn from(c: ScheduleArg) -> Self {
        use cubefilter::gpu::Schedule;
        match c {
            ScheduleArg::Texel => Schedule::PerTexel,
            ScheduleArg::Quad => Schedule::Quad,
            ScheduleArg::Wide => Schedule::Wide,
            ScheduleArg::WideQuad => Schedule::WideQuad,
        }
    }
}
