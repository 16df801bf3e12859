//! The one front door of DCRE (docs/measures.md#dcre (§4)): [`DcreScorer`] scores one depth against many predicted
//! poses with the [`DcreBackend`] the caller chose, or the one [`DcreBackend::auto`] picks for the
//! adapter.
//!
//! | backend | arithmetic | where the depth goes |
//! |---|---|---|
//! | [`DcreBackend::Reference`] | f64, `cpu::dcre` | a texture is read back once |
//! | [`DcreBackend::Fast`] | f32 (the public evaluation's), vectorized CPU kernel | PNG bytes are read in place; a texture is read back once |
//! | [`DcreBackend::Gpu`] | f32, `shaders/dcre.wgsl` | a texture stays on the GPU; only `(sum, count)` per pose comes back |
//!
//! The three agree per frame to about 1e-6 (the f32 backends differ from the reference by f32
//! rounding of `e(u)`; `tests/suite/measures_dcre.rs` states the tolerances).

use rayon::prelude::*;

use crate::camera::{Intrinsics, Pose};
use crate::error::{Error, Result};
use crate::gpu::readback;
use crate::gpu::Gpu;
use crate::image::{DepthImage, Image};
use crate::measures::dcre::{Dcre, DcreItem, DcreOptions, DepthSource};
use crate::measures::fast::{self, Simd};
use crate::measures::reference;

/// Which implementation computes DCRE.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DcreBackend {
    /// The f64 CPU reference of docs/measures.md#dcre (§4) (`cpu::dcre`): a plain loop, slow, the
    /// ground truth the other two are tested against.
    Reference,
    /// The f32 CPU kernel with the public evaluation's f32 semantics: vectorized (AVX2 when the CPU
    /// has it), one thread per pose, poses in parallel on the current rayon pool. The choice on a
    /// CPU adapter such as lavapipe.
    Fast,
    /// The WGSL shader `shaders/dcre.wgsl`: one dispatch for all poses, only scalars
    /// come back. The choice on a real GPU.
    Gpu,
}

impl DcreBackend {
    /// [`DcreBackend::Gpu`] on a real GPU adapter, [`DcreBackend::Fast`] on a CPU adapter (where
    /// the vectorized CPU kernel is faster than the shader run by the software rasterizer).
    pub fn auto(gpu: &Gpu) -> DcreBackend {
        if gpu.is_cpu() {
            DcreBackend::Fast
        } else {
            DcreBackend::Gpu
        }
    }

    /// `"reference"`, `"fast"` or `"gpu"`.
    pub(crate) fn name(self) -> &'static str {
        match self {
            DcreBackend::Reference => "reference",
            DcreBackend::Fast => "fast",
            DcreBackend::Gpu => "gpu",
        }
    }
}

impl std::fmt::Display for DcreBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// DCRE of one depth against many predictions, on the backend chosen at construction.
///
/// ```no_run
/// # fn main() -> relocbench::Result<()> {
/// use relocbench::measures::{DcreBackend, DcreOptions, DcreScorer, DepthSource};
/// use relocbench::{DepthImage, Gpu, GpuOptions, Image, Intrinsics, Pose};
///
/// let gpu = Gpu::new(&GpuOptions::cpu())?;
/// let scorer = DcreScorer::new(Some(&gpu), DcreBackend::auto(&gpu), DcreOptions::default())?;
/// let k = Intrinsics::new(50.0, 50.0, 15.5, 11.5, 32, 24);
/// let depth: DepthImage = Image::from_vec(32, 24, vec![2.0; 32 * 24]);
/// let gt = Pose::IDENTITY;
/// let scores = scorer.score(DepthSource::Image(&depth), &k, &gt, &[gt])?;
/// assert_eq!(scores, vec![Some(0.0)]);
/// # Ok(())
/// # }
/// ```
#[derive(Debug)]
pub struct DcreScorer {
    backend: DcreBackend,
    options: DcreOptions,
    gpu: Option<Gpu>,
    shader: Option<Dcre>,
}

impl DcreScorer {
    /// A scorer on `backend`. `gpu` is required for [`DcreBackend::Gpu`] (an error without it) and
    /// for scoring a [`DepthSource::Texture`] on a CPU backend (read back through it); the CPU
    /// backends otherwise need none. `options.strategy` matters to the GPU backend only.
    pub fn new(gpu: Option<&Gpu>, backend: DcreBackend, options: DcreOptions) -> Result<DcreScorer> {
        let shader = match (backend, gpu) {
            (DcreBackend::Gpu, Some(g)) => Some(Dcre::new(g, options)),
            (DcreBackend::Gpu, None) => {
                return Err(Error::invalid("DCRE scorer", "the gpu backend needs a Gpu"));
            }
            _ => None,
        };
        Ok(DcreScorer { backend, options, gpu: gpu.cloned(), shader })
    }

    /// The backend it runs.
    pub(crate) fn backend(&self) -> DcreBackend {
        self.backend
    }

    /// The shader pipelines of the GPU backend (the pruned pose novelty search drives them).
    pub(crate) fn shader(&self) -> Option<&Dcre> {
        self.shader.as_ref()
    }

    /// DCRE of each item (its own depth, intrinsics, ground truth and prediction), in order;
    /// `None` where the item's depth has no valid pixel. On the GPU backend all items go to the
    /// shader in as few dispatches as the buffer limits allow, with one wait at the end; on the CPU
    /// backends each item is scored as [`DcreScorer::score`] scores one pose. Errors when an item's
    /// depth size differs from its intrinsics, or as [`DcreScorer::score`].
    pub fn frames(&self, items: &[DcreItem]) -> Result<Vec<Option<f64>>> {
        if let Some(shader) = &self.shader {
            return shader.frames(items);
        }
        items
            .iter()
            .enumerate()
            .map(|(i, it)| {
                it.depth.check(&it.intrinsics, &format!("DCRE item {i}"))?;
                let one = self.score(it.depth, &it.intrinsics, &it.gt, std::slice::from_ref(&it.pred))?;
                Ok(one[0])
            })
            .collect()
    }

    /// DCRE of `depth` (rendered or read at the ground-truth pose `gt`, intrinsics `k`) with each
    /// pose of `preds` as the prediction, in order; `None` where no pixel has depth. Errors when
    /// the depth's size differs from `k`, when a texture is not `R32Float` with `COPY_SRC`, or when
    /// a CPU backend gets a texture but was built without its `Gpu`.
    pub fn score(
        &self,
        depth: DepthSource,
        k: &Intrinsics,
        gt: &Pose,
        preds: &[Pose],
    ) -> Result<Vec<Option<f64>>> {
        depth.check(k, "DCRE depth")?;
        if let Some(shader) = &self.shader {
            return shader.one_depth_many_poses(depth, k, gt, preds);
        }
        let strict = self.options.strict;
        let read_back;
        let depth = match depth {
            DepthSource::Texture(t) => {
                let gpu = self.gpu.as_ref().ok_or_else(|| {
                    Error::invalid("DCRE depth", "a texture needs the scorer to be built with its Gpu")
                })?;
                let bytes = readback::read_textures(gpu, &[t])?.pop().expect("one texture");
                read_back = Image::from_vec(t.width(), t.height(), bytemuck::pod_collect_to_vec(&bytes));
                DepthSource::Image(&read_back)
            }
            d => d,
        };
        Ok(match (self.backend, depth) {
            (DcreBackend::Reference, DepthSource::Image(d)) => {
                preds.par_iter().map(|p| reference::dcre(d, k, gt, p, strict)).collect()
            }
            (DcreBackend::Reference, DepthSource::MillimetresBe { bytes, width, height }) => {
                let d = metres_of_mm_be(bytes, width, height);
                preds.par_iter().map(|p| reference::dcre(&d, k, gt, p, strict)).collect()
            }
            (_, DepthSource::Image(d)) => {
                preds.par_iter().map(|p| fast::dcre_metres_serial(d, k, gt, p, strict)).collect()
            }
            (_, DepthSource::MillimetresBe { bytes, width, .. }) => {
                let data: &[[u8; 2]] = bytemuck::cast_slice(bytes);
                let inv_diag = (1.0 / k.diagonal()) as f32;
                preds
                    .par_iter()
                    .map(|p| {
                        let m = fast::dcre_rows_scaled(k, gt, p, 1e-3);
                        let (sum, n) =
                            fast::sum_mm_be(data, width as usize, 0, &m, inv_diag, strict, Simd::Auto);
                        (n > 0).then(|| sum / n as f64)
                    })
                    .collect()
            }
            (_, DepthSource::Texture(_)) => unreachable!("read back above"),
        })
    }
}

/// Metres of big-endian millimetre samples (`v / 1000` in f32, as the evaluation's PNG reader).
fn metres_of_mm_be(bytes: &[u8], width: u32, height: u32) -> DepthImage {
    let data = bytes.chunks_exact(2).map(|b| u16::from_be_bytes([b[0], b[1]]) as f32 / 1000.0).collect();
    Image::from_vec(width, height, data)
}
