//! A pipeline's shader specialised before the driver sees it: its override constants folded in
//! by naga, the branches they decide cut away, and what is left unreachable dropped.
//!
//! A driver such as lavapipe translates and optimises a pipeline's whole SPIR-V on every run
//! (its shader cache keeps only the machine code), and gather.wgsl carries every kernel, both
//! kinds of source and the moments path in one module, steered by overrides that wgpu folds
//! into constants but leaves as branches, each inlined into every call. Cut here, a gather's
//! SPIR-V is about a tenth smaller and lavapipe builds it in a fifth to a third less time; what
//! it runs computes the same bits (docs/measurements.md, "Pipelines specialised before the
//! driver"). The tests specialise every variant the gathers build, so a shader that naga could
//! not specialise fails them rather than quietly costing the time again.

use std::borrow::Cow;

use naga::{Block, Expression, Literal, Module, Statement};

/// A pass's WGSL (`shaders/<name>.wgsl`), parsed and validated once, from which each
/// pipeline's module is specialised; where naga cannot do that, the whole module with its
/// overrides, made on first need.
pub(super) struct Shader {
    name: &'static str,
    source: &'static str,
    parsed: Option<(Module, naga::valid::ModuleInfo)>,
    whole: std::sync::OnceLock<wgpu::ShaderModule>,
}

impl Shader {
    /// `source` (a pass without the shared helpers) parsed and validated.
    pub(super) fn new(name: &'static str, source: &'static str) -> Shader {
        let assembled = super::shaders::assemble(source);
        let parsed = super::shaders::validate(name, &assembled).ok();
        Shader {
            name,
            source,
            parsed,
            whole: std::sync::OnceLock::new(),
        }
    }

    /// `entry`'s module with `constants` set (labelled `label`), and the constants its
    /// pipeline must still set: none where it is specialised.
    pub(super) fn module<'a>(
        &'a self,
        device: &wgpu::Device,
        label: &str,
        entry: &str,
        constants: &'a [(&'a str, f64)],
    ) -> (Cow<'a, wgpu::ShaderModule>, &'a [(&'a str, f64)]) {
        match self.specialised(entry, constants) {
            Some(module) => {
                let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some(label),
                    source: wgpu::ShaderSource::Naga(Cow::Owned(module)),
                });
                (Cow::Owned(module), &[])
            }
            None => {
                let whole = self
                    .whole
                    .get_or_init(|| super::device::shader_module(device, self.name, self.source));
                (Cow::Borrowed(whole), constants)
            }
        }
    }

    /// The module of `entry` alone with `constants` folded in and the branches they decide cut
    /// away, validated; `None` where naga cannot make it (an unknown constant or entry point,
    /// which the whole module then reports as wgpu does).
    fn specialised(&self, entry: &str, constants: &[(&str, f64)]) -> Option<Module> {
        let (module, info) = self.parsed.as_ref()?;
        let constants: naga::back::PipelineConstants = constants
            .iter()
            .map(|&(name, value)| (name.to_owned(), value))
            .collect();
        let (module, _) = naga::back::pipeline_constants::process_overrides(
            module,
            info,
            Some((naga::ShaderStage::Compute, entry)),
            &constants,
        )
        .ok()?;
        let mut module = module.into_owned();
        if module.entry_points.len() != 1 {
            return None;
        }
        cut_decided_branches(&mut module);
        naga::compact::compact(&mut module, naga::compact::KeepUnused::No);
        super::shaders::validator().validate(&module).ok()?;
        Some(module)
    }
}

/// Every `if` of `module` whose condition is a constant replaced by the block it takes, and
/// the statements after one that cannot be passed (a `return`, `break`, …) dropped.
fn cut_decided_branches(module: &mut Module) {
    let Module {
        constants,
        global_expressions,
        functions,
        entry_points,
        ..
    } = module;
    let bodies = functions
        .iter_mut()
        .map(|(_, f)| f)
        .chain(entry_points.iter_mut().map(|e| &mut e.function));
    for f in bodies {
        let known = |h| constant_bool(constants, global_expressions, &f.expressions, h);
        cut_block(&mut f.body, &known);
        // A `let` in a branch cut away would keep its value, and what that calls, alive
        // through `compact`; the names only label the SPIR-V.
        f.named_expressions.clear();
    }
}

/// The value of condition `h` (in a function's `expressions`) where it is a constant: a literal,
/// or a module constant (an override folded in) whose value is one.
fn constant_bool(
    constants: &naga::Arena<naga::Constant>,
    global_expressions: &naga::Arena<Expression>,
    expressions: &naga::Arena<Expression>,
    h: naga::Handle<Expression>,
) -> Option<bool> {
    match expressions[h] {
        Expression::Literal(Literal::Bool(b)) => Some(b),
        Expression::Constant(c) => match global_expressions[constants[c].init] {
            Expression::Literal(Literal::Bool(b)) => Some(b),
            _ => None,
        },
        _ => None,
    }
}

/// [`cut_decided_branches`] within `block`, `known` telling a condition's value where it is
/// a constant.
fn cut_block(block: &mut Block, known: &dyn Fn(naga::Handle<Expression>) -> Option<bool>) {
    let mut cut_at = None;
    for (i, statement) in block.iter_mut().enumerate() {
        if let Statement::If {
            condition,
            accept,
            reject,
        } = statement
        {
            if let Some(taken) = known(*condition) {
                let kept = std::mem::take(if taken { accept } else { reject });
                *statement = Statement::Block(kept);
            }
        }
        match statement {
            Statement::Block(b) => cut_block(b, known),
            Statement::If { accept, reject, .. } => {
                cut_block(accept, known);
                cut_block(reject, known);
            }
            Statement::Switch { cases, .. } => {
                for case in cases {
                    cut_block(&mut case.body, known);
                }
            }
            Statement::Loop {
                body, continuing, ..
            } => {
                cut_block(body, known);
                cut_block(continuing, known);
            }
            _ => {}
        }
        if cut_at.is_none() && leaves(statement) {
            cut_at = Some(i + 1);
        }
    }
    if let Some(end) = cut_at {
        block.cull(end..);
    }
}

/// Whether control never passes `statement` to the one after it.
fn leaves(statement: &Statement) -> bool {
    match statement {
        Statement::Return { .. } | Statement::Kill | Statement::Break | Statement::Continue => true,
        Statement::Block(b) => b.last().is_some_and(leaves),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether any `if` in `block` still has a constant condition.
    fn decided_left(
        block: &Block,
        known: &dyn Fn(naga::Handle<Expression>) -> Option<bool>,
    ) -> bool {
        block.iter().any(|s| match s {
            Statement::If {
                condition,
                accept,
                reject,
            } => {
                known(*condition).is_some()
                    || decided_left(accept, known)
                    || decided_left(reject, known)
            }
            Statement::Block(b) => decided_left(b, known),
            Statement::Switch { cases, .. } => cases.iter().any(|c| decided_left(&c.body, known)),
            Statement::Loop {
                body, continuing, ..
            } => decided_left(body, known) || decided_left(continuing, known),
            _ => false,
        })
    }

    fn any_decided_left(m: &Module) -> bool {
        m.functions
            .iter()
            .map(|(_, f)| f)
            .chain(m.entry_points.iter().map(|e| &e.function))
            .any(|f| {
                let known =
                    |h| constant_bool(&m.constants, &m.global_expressions, &f.expressions, h);
                decided_left(&f.body, &known)
            })
    }

    fn spirv_words(m: &Module, entry: &str) -> usize {
        let info = crate::gpu::shaders::validator().validate(m).expect("valid");
        let options = naga::back::spv::PipelineOptions {
            shader_stage: naga::ShaderStage::Compute,
            entry_point: entry.into(),
        };
        naga::back::spv::write_vec(m, &info, &Default::default(), Some(&options))
            .expect("writes")
            .len()
    }

    /// Every gather pipeline the executor can build (each entry point, kernel, moments and
    /// source) is specialised: no override and no decided branch left, and smaller than
    /// wgpu's own folding of the whole module.
    #[test]
    fn every_gather_variant_is_specialised() {
        let shader = Shader::new("gather", crate::gpu::shaders::GATHER_WGSL);
        let (whole, info) = shader.parsed.as_ref().expect("gather.wgsl parses");
        let entries = crate::gpu::shaders::entry_points();
        let gathers: Vec<&str> = entries
            .iter()
            .filter(|e| e.0 == "gather")
            .map(|e| e.1)
            .collect();
        assert!(gathers.len() >= 6, "{gathers:?}");
        let mut specialised = 0;
        for entry in gathers {
            for kernel in 0..=8u32 {
                for moments in [false, true] {
                    for textured in [false, true] {
                        let constants = [
                            ("KERNEL", kernel as f64),
                            ("MOMENTS", moments as u32 as f64),
                            ("TEXTURE_SOURCE", textured as u32 as f64),
                        ];
                        let what = format!("{entry} kernel {kernel} {moments} {textured}");
                        let m = shader
                            .specialised(entry, &constants)
                            .unwrap_or_else(|| panic!("{what}: not specialised"));
                        assert!(m.overrides.is_empty(), "{what}");
                        assert_eq!(m.entry_points.len(), 1, "{what}");
                        assert!(!any_decided_left(&m), "{what}: a decided branch is left");
                        let pc = constants.iter().map(|&(n, v)| (n.to_owned(), v)).collect();
                        let (folded, _) = naga::back::pipeline_constants::process_overrides(
                            whole,
                            info,
                            Some((naga::ShaderStage::Compute, entry)),
                            &pc,
                        )
                        .expect("wgpu's folding");
                        assert!(any_decided_left(&folded), "{what}: nothing to cut");
                        let (cut, plain) = (spirv_words(&m, entry), spirv_words(&folded, entry));
                        assert!(cut < plain, "{what}: {cut} words against {plain}");
                        specialised += 1;
                    }
                }
            }
        }
        assert!(specialised >= 6 * 9 * 4);
    }

    const TOY: &str = "
override FLAG: bool = false;
@group(0) @binding(0) var<storage, read_write> out: array<f32>;
fn twice_or_next(x: f32) -> f32 {
    if (FLAG) {
        let y = x * 2.0;
        return y;
    }
    let z = x + 1.0;
    return z;
}
@compute @workgroup_size(1)
fn main() {
    out[0] = twice_or_next(out[0]);
}
";

    /// The branch an override decides is kept alone, what follows a `return` it ends in is
    /// dropped, and a constant that is not the shader's leaves it to be built whole.
    #[test]
    fn keeps_the_branch_taken_and_nothing_after_it() {
        let shader = Shader::new("toy", TOY);
        let body_len = |m: &Module| {
            let f = m.functions.iter().next().expect("one function").1;
            (
                f.body.len(),
                f.body.iter().any(|s| matches!(s, Statement::Return { .. })),
            )
        };
        let taken = shader
            .specialised("main", &[("FLAG", 1.0)])
            .expect("specialised");
        assert!(!any_decided_left(&taken));
        let f = taken.functions.iter().next().unwrap().1;
        // The branch's block, ending in its return, and nothing after it.
        assert!(matches!(f.body.last(), Some(Statement::Block(b)) if leaves(b.last().unwrap())));
        assert_eq!(body_len(&taken), (1, false));
        let not_taken = shader
            .specialised("main", &[("FLAG", 0.0)])
            .expect("specialised");
        assert!(!any_decided_left(&not_taken));
        assert!(body_len(&not_taken).1, "the return after the branch stays");
        assert!(shader.specialised("main", &[("NOT_THERE", 1.0)]).is_none());
        assert!(shader.specialised("other", &[("FLAG", 1.0)]).is_none());
    }
}
