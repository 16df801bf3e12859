//! The re-localizer: fern retrieval of keyframes, then ICP of the query's depth against the
//! training scan rendered at each candidate (docs/baseline.md).

use std::time::{Duration, Instant};

use relocbench::glam::DMat4;
use relocbench::icp::{
    depth_pyramid, Alignment, GpuPointMap, Icp, IcpOptions, IcpPair, IcpReducer, PointMap,
};
use relocbench::{
    ColorImage, DepthImage, Error, Gpu, GpuModel, Intrinsics, Model, Pose, RenderOptions, Renderer, Result,
    Targets,
};

use crate::ferns::{FernEncoder, KeyframeDb};

/// The method's parameters (docs/baseline.md#parameters).
#[derive(Clone, Debug, PartialEq)]
pub struct FernsOptions {
    /// Number of ferns (4 binary tests each: R, G, B, D). Default 500.
    pub ferns: usize,
    /// Seed of the ferns' pixels and thresholds. Default 1.
    pub seed: u64,
    /// Long side of the code image in pixels (the short side keeps the aspect). Default 40
    /// (Glocker et al.'s 40×30; 30×40 for RIO10's portrait frames, 23×40 at 540×960).
    pub code_long_side: u32,
    /// Gaussian blur σ of the code image (pixels). Default 2.5.
    pub sigma: f64,
    /// Depth thresholds are uniform in this range (metres). Default 0.8–4.0.
    pub depth_range: (f64, f64),
    /// Keyframes retrieved and refined by ICP. Default 5.
    pub candidates: usize,
    /// Halvings of the query depth before its finest ICP level (2: 540×960 → 135×240). Default 2.
    pub icp_halvings: usize,
    /// The ICP schedule ([`IcpOptions::default`]).
    pub icp: IcpOptions,
    /// Depth-jump gate of the pyramid and the normals (metres). Default 0.05.
    pub max_jump: f64,
    /// `ferns_icp` predicts only when at least this fraction of the query's usable depth pixels
    /// pair with the model after refinement (finest gates). Default 0.75.
    pub min_inlier_fraction: f64,
}

impl Default for FernsOptions {
    fn default() -> Self {
        FernsOptions {
            ferns: 500,
            seed: 1,
            code_long_side: 40,
            sigma: 2.5,
            depth_range: (0.8, 4.0),
            candidates: 5,
            icp_halvings: 2,
            icp: IcpOptions::default(),
            max_jump: 0.05,
            min_inlier_fraction: 0.75,
        }
    }
}

/// Wall time of one query's stages.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Encoding the query and ranking the keyframes.
    pub retrieval: Duration,
    /// Rendering the model's depth at the candidates and reading it back.
    pub render: Duration,
    /// Pyramids, point maps and their upload (query and candidates).
    pub maps: Duration,
    /// Each ICP level over all candidates, finest first (the finest level runs in the refinement
    /// round only, so its entry is 0 when there is more than one level).
    pub icp: Vec<Duration>,
    /// The refinement round: render at the best candidate's estimate, its maps, ICP at the
    /// finest level.
    pub refine: Duration,
}

impl StageTimes {
    /// The sum of the stages.
    pub fn total(&self) -> Duration {
        self.retrieval + self.render + self.maps + self.icp.iter().sum::<Duration>() + self.refine
    }

    /// Adds `other` stage by stage.
    pub fn add(&mut self, other: &StageTimes) {
        self.retrieval += other.retrieval;
        self.render += other.render;
        self.maps += other.maps;
        if self.icp.len() < other.icp.len() {
            self.icp.resize(other.icp.len(), Duration::ZERO);
        }
        for (a, b) in self.icp.iter_mut().zip(&other.icp) {
            *a += *b;
        }
        self.refine += other.refine;
    }
}

/// What one query gives.
#[derive(Clone, Debug, PartialEq)]
pub struct QueryResult {
    /// `ferns`: the nearest keyframe's pose (`None` only without keyframes).
    pub ferns: Option<Pose>,
    /// `ferns_icp`: the refined pose of the best candidate, `None` when its inlier fraction is
    /// under [`FernsOptions::min_inlier_fraction`].
    pub ferns_icp: Option<Pose>,
    /// The retrieved keyframes `(index, block-Hamming dissimilarity)`, nearest first.
    pub nearest: Vec<(usize, f64)>,
    /// Which of them ICP chose.
    pub chosen: Option<usize>,
    /// The chosen estimate's inlier fraction after refinement (0 when none).
    pub inlier_fraction: f64,
    /// Its RMS point-to-plane residual (metres).
    pub rms: f64,
    /// Stage times.
    pub times: StageTimes,
}

/// A random-ferns keyframe database over a training scan, with ICP refinement against the scan.
#[derive(Debug)]
pub struct Relocalizer {
    renderer: Renderer,
    model: GpuModel,
    encoder: FernEncoder,
    db: KeyframeDb,
    coarse: Icp,
    fine: Icp,
    options: FernsOptions,
}

/// The intrinsics of a depth image halved `n` times ([`relocbench::icp::downsample_depth`]).
pub fn halved(k: &Intrinsics, n: usize) -> Intrinsics {
    (0..n).fold(*k, |k, _| {
        let mut h = k.scaled(0.5);
        h.width = k.width / 2;
        h.height = k.height / 2;
        h
    })
}

impl Relocalizer {
    /// A relocalizer over `model` (the training scan `M_0`) for frames of `frame_size` (width,
    /// height: the code image keeps its aspect), with no keyframes yet.
    pub fn new(
        gpu: &Gpu,
        model: &Model,
        frame_size: (u32, u32),
        options: FernsOptions,
    ) -> Result<Relocalizer> {
        if options.ferns == 0 || options.candidates == 0 || options.icp.levels.is_empty() {
            return Err(Error::Invalid {
                what: "ferns options".into(),
                message: "ferns, candidates and ICP levels must be at least 1".into(),
            });
        }
        let renderer = Renderer::new(gpu, RenderOptions::default());
        let model = renderer.upload(model)?;
        let (w, h) = frame_size;
        let s = options.code_long_side as f64 / w.max(h) as f64;
        let (cw, ch) = (((w as f64 * s).round() as u32).max(1), ((h as f64 * s).round() as u32).max(1));
        let encoder =
            FernEncoder::new(options.ferns, cw, ch, options.sigma, options.depth_range, options.seed);
        let fine_options = IcpOptions { levels: vec![options.icp.levels[0]], ..options.icp.clone() };
        let coarse_levels =
            if options.icp.levels.len() > 1 { &options.icp.levels[1..] } else { &options.icp.levels[..] };
        let coarse_options = IcpOptions { levels: coarse_levels.to_vec(), ..options.icp.clone() };
        Ok(Relocalizer {
            renderer,
            model,
            encoder,
            db: KeyframeDb::default(),
            coarse: Icp::new(IcpReducer::new(gpu), coarse_options),
            fine: Icp::new(IcpReducer::new(gpu), fine_options),
            options,
        })
    }

    /// The fern encoder.
    pub fn encoder(&self) -> &FernEncoder {
        &self.encoder
    }

    /// The keyframe database.
    pub fn keyframes(&self) -> &KeyframeDb {
        &self.db
    }

    /// The options.
    pub fn options(&self) -> &FernsOptions {
        &self.options
    }

    /// Adds a training frame as a keyframe (every training frame is one: docs/baseline.md).
    pub fn add_keyframe(&mut self, id: String, pose: Pose, color: &ColorImage, depth: &DepthImage) {
        let code = self.encoder.encode(color, depth);
        self.db.add(id, pose, code);
    }

    /// Point maps of levels `skip..levels` of a depth image's pyramid, finest first, uploaded.
    fn maps(
        &self,
        depth: &DepthImage,
        k: &Intrinsics,
        skip: usize,
        levels: usize,
    ) -> Result<Vec<GpuPointMap>> {
        let pyramid = depth_pyramid(depth, k, levels, self.options.max_jump)?;
        pyramid[skip..]
            .iter()
            .map(|(d, kk)| {
                Ok(self.fine.reducer().upload(&PointMap::from_depth(d, kk, self.options.max_jump)?))
            })
            .collect()
    }

    fn render_depths(&self, poses: &[Pose], k: &Intrinsics) -> Result<Vec<DepthImage>> {
        let frames = self.renderer.render_batch(&self.model, poses, k, Targets::DEPTH)?;
        Ok(self.renderer.read_batch(&frames)?.into_iter().map(|f| f.depth.expect("depth rendered")).collect())
    }

    /// Re-localizes a query frame: colour, depth (metres) and its camera `k` (the depth's size).
    pub fn query(&self, color: &ColorImage, depth: &DepthImage, k: &Intrinsics) -> Result<QueryResult> {
        let mut times = StageTimes::default();
        let t = Instant::now();
        let code = self.encoder.encode(color, depth);
        let nearest = self.db.nearest(&code, self.options.candidates);
        times.retrieval = t.elapsed();
        let mut result = QueryResult {
            ferns: nearest.first().map(|&(i, _)| self.db.keyframes[i].pose),
            ferns_icp: None,
            nearest,
            chosen: None,
            inlier_fraction: 0.0,
            rms: 0.0,
            times,
        };
        if result.nearest.is_empty() {
            return Ok(result);
        }
        let icp_k = halved(k, self.options.icp_halvings);
        let t = Instant::now();
        let candidates: Vec<Pose> = result.nearest.iter().map(|&(i, _)| self.db.keyframes[i].pose).collect();
        let rendered = self.render_depths(&candidates, &icp_k)?;
        result.times.render = t.elapsed();
        let t = Instant::now();
        // The coarse levels for every candidate, the finest level for the best one only.
        let levels = self.options.icp.levels.len();
        let first = (levels > 1) as usize;
        let halvings = self.options.icp_halvings;
        let source = self.maps(depth, k, halvings, halvings + levels)?;
        let targets: Vec<Vec<GpuPointMap>> =
            rendered.iter().map(|d| self.maps(d, &icp_k, first, levels)).collect::<Result<_>>()?;
        result.times.maps = t.elapsed();
        let pairs: Vec<IcpPair<'_>> = targets
            .iter()
            .map(|t| IcpPair { source: &source[first..], target: t, initial: DMat4::IDENTITY })
            .collect();
        let (alignments, level_times) = self.coarse.align(&pairs)?;
        result.times.icp = vec![Duration::ZERO; first];
        result.times.icp.extend(level_times);
        let Some(best) = best_alignment(&alignments) else {
            return Ok(result);
        };
        let t = Instant::now();
        let estimate = Pose::new(candidates[best].world_from_camera * alignments[best].target_from_source);
        let again = self.render_depths(&[estimate], &icp_k)?;
        let target = self.maps(&again[0], &icp_k, 0, 1)?;
        let pair = IcpPair { source: &source[..1], target: &target, initial: DMat4::IDENTITY };
        let (refined, _) = self.fine.align(&[pair])?;
        result.times.refine = t.elapsed();
        let a = &refined[0];
        result.chosen = Some(best);
        if a.solved {
            result.inlier_fraction = a.inlier_fraction();
            result.rms = a.sums.rms();
            let pose = Pose::new(estimate.world_from_camera * a.target_from_source);
            if result.inlier_fraction >= self.options.min_inlier_fraction && pose.is_valid() {
                result.ferns_icp = Some(pose);
            }
        }
        Ok(result)
    }
}

/// The alignment with the largest inlier fraction (then the smaller RMS residual, then the
/// earlier candidate) among those solved.
fn best_alignment(alignments: &[Alignment]) -> Option<usize> {
    (0..alignments.len()).filter(|&i| alignments[i].solved).min_by(|&a, &b| {
        let (x, y) = (&alignments[a], &alignments[b]);
        y.inlier_fraction()
            .total_cmp(&x.inlier_fraction())
            .then(x.sums.rms().total_cmp(&y.sums.rms()))
            .then(a.cmp(&b))
    })
}
