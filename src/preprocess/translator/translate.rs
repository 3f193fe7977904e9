//! The translator: an ONNX image-to-image generator run with ONNX Runtime.

use std::path::Path;
use std::sync::{Arc, Mutex, PoisonError};

use ort::session::builder::GraphOptimizationLevel;
use ort::session::Session;
use ort::value::{Tensor, TensorElementType, ValueType};

use super::cache::{translator_key, TranslationCache};
use super::device::ExecutionDevice;
use super::mapping::{frame_to_input, output_to_gray, OutputMapping};
use super::model::{ModelInfo, ModelKind, TensorDesc};
use super::runtime::OnnxRuntime;
use super::style::resolve_style;
use super::TranslatorOptions;
use crate::error::{Error, Result};
use crate::frame::{GrayImage, ThermalFrame};
use crate::preprocess::{Preprocessor, PreprocessorPair, Rescale, StyleChoice, TranslatorMode};

/// A model output: its shape `[1, C, H, W]` and values in NCHW order.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputTensor {
    /// `[1, C, H, W]`.
    pub shape: [usize; 4],
    /// `C · H · W` values.
    pub data: Vec<f32>,
}

/// A learned thermal translator (see the [module docs](super) for the whole recipe).
///
/// Loading checks the model's interface ([`ModelInfo`]) and resolves the style code once;
/// [`translate`](Self::translate) then maps a raw frame to the model input, runs it and maps
/// the output back to an 8-bit image of the frame's size.
///
/// `Send + Sync`: ort 2.0.0-rc.15's `Session::run` takes `&mut self`, so the session sits in a
/// `Mutex`; concurrent [`apply`](Preprocessor::apply) calls run their pre- and
/// post-processing in parallel and take turns for the model run, which itself uses
/// [`TranslatorOptions::threads`] ONNX Runtime threads (graph optimisation level 3, one
/// inter-op thread, intra-op spinning off).
pub struct Translator {
    info: ModelInfo,
    session: Mutex<Session>,
    style: Option<Vec<f32>>,
    style_label: String,
    mapping: OutputMapping,
    threads: usize,
    cache: Option<TranslationCache>,
}

impl std::fmt::Debug for Translator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Translator")
            .field("info", &self.info)
            .field("style", &self.style)
            .field("mapping", &self.mapping)
            .field("threads", &self.threads)
            .field("cache", &self.cache)
            .finish_non_exhaustive()
    }
}

fn ort_error(path: &Path, what: &str, e: impl std::fmt::Display) -> Error {
    Error::Model {
        path: path.to_path_buf(),
        reason: format!("{what}: {e}"),
    }
}

fn describe(name: &str, dtype: &ValueType) -> TensorDesc {
    match dtype {
        ValueType::Tensor { ty, shape, .. } => TensorDesc {
            name: name.to_string(),
            element: if *ty == TensorElementType::Float32 {
                "f32".into()
            } else {
                ty.to_string()
            },
            shape: Some(shape.iter().copied().collect()),
        },
        other => TensorDesc {
            name: name.to_string(),
            element: format!("{other:?}"),
            shape: None,
        },
    }
}

impl Translator {
    /// Loads `model` with the style `style` (see [`resolve_style`](super::resolve_style)).
    ///
    /// Errors: [`Error::OnnxRuntime`] if the library cannot be found or loaded;
    /// [`Error::Io`] if the model file cannot be read; [`Error::Model`] naming the model if
    /// ONNX Runtime rejects it (corrupt, truncated, unsupported operator) or its interface is
    /// not a translator's (see [`ModelInfo::from_description`]), for a style code of the wrong
    /// length or a style asked of a model without a style input;
    /// [`Error::InvalidParameter`] for zero threads.
    pub fn load(
        model: impl AsRef<Path>,
        style: &StyleChoice,
        options: &TranslatorOptions,
    ) -> Result<Self> {
        let path = model.as_ref();
        if options.threads == 0 {
            return Err(Error::param("threads", "must be at least 1"));
        }
        let meta = std::fs::metadata(path).map_err(|e| Error::io(path, e))?;
        if !meta.is_file() {
            return Err(Error::Model {
                path: path.to_path_buf(),
                reason: "not a file".into(),
            });
        }
        let runtime = OnnxRuntime::get(options.onnxruntime.as_deref())?;
        let builder_err = |e: ort::Error<ort::session::builder::SessionBuilder>| {
            ort_error(path, "cannot configure the session", e)
        };
        let mut builder = Session::builder(runtime.environment())
            .map_err(|e| ort_error(path, "cannot create a session", e))?
            .with_optimization_level(GraphOptimizationLevel::Level3)
            .map_err(builder_err)?
            .with_intra_threads(options.threads)
            .map_err(builder_err)?
            .with_inter_threads(1)
            .map_err(builder_err)?
            .with_parallel_execution(false)
            .map_err(builder_err)?
            // Worker threads sleep between runs instead of spinning: between two runs the
            // caller resizes and quantises on the CPU, where a spinning worker only competes.
            .with_intra_op_spinning(false)
            .map_err(builder_err)?;
        if let ExecutionDevice::Cuda { device_id } = options.device {
            let cuda = ort::ep::CUDA::default()
                .with_device_id(device_id)
                .build()
                .error_on_failure();
            builder = builder.with_execution_providers([cuda]).map_err(|e| {
                ort_error(
                    path,
                    &format!(
                        "cannot run on {}: ONNX Runtime did not register its CUDA execution \
                         provider (it needs the GPU build of ONNX Runtime, e.g. \
                         scripts/fetch-onnxruntime --gpu, with CUDA, cuDNN and a GPU)",
                        options.device
                    ),
                    e,
                )
            })?;
        }
        let session = builder
            .commit_from_file(path)
            .map_err(|e| ort_error(path, "ONNX Runtime cannot load it", e))?;
        let inputs: Vec<TensorDesc> = session
            .inputs()
            .iter()
            .map(|o| describe(o.name(), o.dtype()))
            .collect();
        let outputs: Vec<TensorDesc> = session
            .outputs()
            .iter()
            .map(|o| describe(o.name(), o.dtype()))
            .collect();
        let mut metadata = std::collections::BTreeMap::new();
        if let Ok(md) = session.metadata() {
            for key in md.custom_keys().unwrap_or_default() {
                if let Some(value) = md.custom(&key) {
                    metadata.insert(key, value);
                }
            }
        }
        let info = ModelInfo::from_description(path, &inputs, &outputs, metadata)?;
        let code = match info.kind {
            ModelKind::Munit { style_dim } => Some(resolve_style(style, path, style_dim)?),
            ModelKind::CycleGan => {
                if *style != StyleChoice::Default {
                    return Err(Error::Model {
                        path: path.to_path_buf(),
                        reason: format!(
                            "has no style input (CycleGAN-type); the style {style:?} cannot be \
                             used"
                        ),
                    });
                }
                None
            }
        };
        let style_label = match style {
            StyleChoice::Default => String::new(),
            StyleChoice::Seed(s) => format!(":style={s}"),
            StyleChoice::Named(n) => format!(":style={n}"),
            StyleChoice::File(p) => format!(":style={}", p.display()),
        };
        let mapping = OutputMapping {
            range: info.layout.range,
            stretch: options.stretch,
        };
        let cache = match &options.cache_dir {
            None => None,
            Some(root) => {
                let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
                // The device too: a GPU's kernels need not round as the CPU's do.
                let recipe = format!("{:?} {:?} {}", mapping, info.layout, options.device);
                let key = translator_key(&bytes, code.as_deref(), &recipe);
                let description = format!(
                    "translations of {} ({} bytes), style {}, {recipe}\n",
                    path.display(),
                    bytes.len(),
                    match &code {
                        Some(c) => format!("{c:?}"),
                        None => "none".into(),
                    }
                );
                Some(TranslationCache::open(root, key, &description)?)
            }
        };
        Ok(Self {
            mapping,
            cache,
            info,
            session: Mutex::new(session),
            style: code,
            style_label,
            threads: options.threads,
        })
    }

    /// The model's checked interface.
    pub fn info(&self) -> &ModelInfo {
        &self.info
    }

    /// The style code in use (MUNIT-type models).
    pub fn style(&self) -> Option<&[f32]> {
        self.style.as_deref()
    }

    /// Runs the model on one input tensor `[1, C, H, W]` (NCHW values, as
    /// [`frame_to_input`](super::frame_to_input) makes them), with `style` instead of the
    /// translator's own code when given. The low-level entry for parity tests.
    ///
    /// Errors: [`Error::InvalidParameter`] for an input or style of the wrong length, or a
    /// style given to a model without a style input; [`Error::Model`] naming the model if the
    /// run fails or the output is not `[1, 1|3, H, W]` f32.
    pub fn run_tensor(&self, input: &[f32], style: Option<&[f32]>) -> Result<OutputTensor> {
        let path = &self.info.path;
        let l = &self.info.layout;
        if input.len() != l.len() {
            return Err(Error::param(
                "input",
                format!(
                    "{} values, the model takes [1, {}, {}, {}] = {}",
                    input.len(),
                    l.channels,
                    l.height,
                    l.width,
                    l.len()
                ),
            ));
        }
        let x = Tensor::from_array(([1usize, l.channels, l.height, l.width], input.to_vec()))
            .map_err(|e| ort_error(path, "cannot build the input tensor", e))?;
        let mut feeds = vec![(self.info.image_input.as_str(), x)];
        match (&self.info.style_input, style.or(self.style.as_deref())) {
            (Some((name, shape)), Some(code)) => {
                let dims: Vec<usize> = shape.iter().map(|&d| d as usize).collect();
                if code.len() != dims.iter().product::<usize>() {
                    return Err(Error::param(
                        "style",
                        format!(
                            "{} values, the model's style input is {shape:?}",
                            code.len()
                        ),
                    ));
                }
                let s = Tensor::from_array((dims, code.to_vec()))
                    .map_err(|e| ort_error(path, "cannot build the style tensor", e))?;
                feeds.push((name.as_str(), s));
            }
            (None, Some(_)) => {
                return Err(Error::param(
                    "style",
                    format!("{} has no style input", path.display()),
                ))
            }
            (Some(_), None) | (None, None) => {}
        }
        let mut session = self.session.lock().unwrap_or_else(PoisonError::into_inner);
        let outputs = session
            .run(feeds)
            .map_err(|e| ort_error(path, "the model run failed", e))?;
        let value = outputs
            .get(&self.info.output)
            .ok_or_else(|| ort_error(path, "no output", &self.info.output))?;
        let (shape, data) = value
            .try_extract_tensor::<f32>()
            .map_err(|e| ort_error(path, "output is not an f32 tensor", e))?;
        let dims: Vec<i64> = shape.iter().copied().collect();
        let ok = matches!(dims[..], [1, c, h, w] if (c == 1 || c == 3) && h > 0 && w > 0);
        if !ok {
            return Err(Error::Model {
                path: path.to_path_buf(),
                reason: format!(
                    "output '{}' has shape {dims:?}, expected [1, 1|3, H, W]",
                    self.info.output
                ),
            });
        }
        Ok(OutputTensor {
            shape: [1, dims[1] as usize, dims[2] as usize, dims[3] as usize],
            data: data.to_vec(),
        })
    }

    /// Translates one raw frame to an 8-bit image of the frame's width and, for a model with
    /// a top crop ([`InputLayout::kept_rows`](super::InputLayout::kept_rows)), the kept rows'
    /// height (the frame's height otherwise).
    ///
    /// With a cache folder ([`TranslatorOptions::cache_dir`]) the translation comes from the
    /// cache when it holds one, and goes into it otherwise.
    pub fn translate(&self, frame: &ThermalFrame) -> Result<GrayImage> {
        let (width, height) = (frame.width(), self.info.layout.kept_rows(frame.height()));
        match &self.cache {
            Some(cache) => {
                cache.get_or_translate(frame, width, height, || self.translate_uncached(frame))
            }
            None => self.translate_uncached(frame),
        }
    }

    /// The cache in use, if any.
    pub fn cache(&self) -> Option<&TranslationCache> {
        self.cache.as_ref()
    }

    fn translate_uncached(&self, frame: &ThermalFrame) -> Result<GrayImage> {
        let x = frame_to_input(frame, &self.info.layout);
        let y = self.run_tensor(&x, None)?;
        let [_, c, h, w] = y.shape;
        output_to_gray(
            &y.data,
            c,
            h,
            w,
            &self.mapping,
            frame.width(),
            self.info.layout.kept_rows(frame.height()),
            &self.info.path,
        )
    }

    /// Translates frames one after another (the exported graphs have batch 1); each model run
    /// uses [`TranslatorOptions::threads`] threads. Stops at the first error.
    pub fn translate_batch(&self, frames: &[ThermalFrame]) -> Result<Vec<GrayImage>> {
        frames.iter().map(|f| self.translate(f)).collect()
    }

    /// The preprocessors of the two roles in `mode`: symmetric translates both queries and
    /// database frames (with the same style), asymmetric translates queries only and gives
    /// database frames min-max AGC ([`Rescale::MinMax`]).
    pub fn pair(self: Arc<Self>, mode: TranslatorMode) -> PreprocessorPair {
        match mode {
            TranslatorMode::Symmetric => PreprocessorPair::same(self),
            TranslatorMode::Asymmetric => PreprocessorPair {
                query: self,
                database: Arc::new(Rescale::MinMax),
            },
        }
    }
}

impl Preprocessor for Translator {
    fn name(&self) -> String {
        let file = self
            .info
            .path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        format!("translator:{file}{}", self.style_label)
    }

    fn apply(&self, frame: &ThermalFrame) -> Result<GrayImage> {
        self.translate(frame)
    }
}
