"""thermal-vpr: place recognition on thermal-infrared (TIR) images.

ORB features, a DBoW2-style vocabulary tree with TF-IDF scoring, a keyframe database, loop
closure, thermal preprocessors (min-max AGC, the Shin affine transform, CLAHE, a learned
translator), the Table 1 study and a synthetic day/night thermal world. The library is
written in Rust; this package binds it with PyO3: NumPy
arrays in and out, the GIL released around every heavy call.

>>> import numpy as np, thermal_vpr as tv
>>> frame = np.random.default_rng(0).integers(0, 2**14, (512, 640), dtype=np.uint16)
>>> image = tv.preprocess(frame, "minmax")               # (512, 640) uint8
>>> keypoints, descriptors = tv.Orb(1000).extract(image)  # KEYPOINT_DTYPE, (N, 32) uint8
"""

from ._errors import (
    CorruptFileError,
    FileError,
    InvalidArgumentError,
    OnnxRuntimeError,
    ThermalVprError,
    VocabularyMismatchError,
)
from ._native import (
    BowVector,
    Database,
    Detection,
    FeatureVector,
    LoopCandidate,
    LoopDetector,
    Orb,
    Pipeline,
    Preprocessor,
    Vocabulary,
    __version__,
    load_frame,
    save_frame,
    preprocess,
)
from ._progress import ProgressEvent
from ._types import KEYPOINT_DTYPE
from . import dataset, eval, synth

__all__ = [
    "KEYPOINT_DTYPE",
    "BowVector",
    "CorruptFileError",
    "Database",
    "Detection",
    "FeatureVector",
    "FileError",
    "InvalidArgumentError",
    "LoopCandidate",
    "LoopDetector",
    "OnnxRuntimeError",
    "Orb",
    "Pipeline",
    "Preprocessor",
    "ProgressEvent",
    "ThermalVprError",
    "Vocabulary",
    "VocabularyMismatchError",
    "__version__",
    "dataset",
    "eval",
    "load_frame",
    "save_frame",
    "preprocess",
    "synth",
]
