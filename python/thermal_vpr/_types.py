"""NumPy dtypes of the arrays thermal_vpr returns."""

import numpy as np

#: One ORB keypoint (OpenCV's ``cv::KeyPoint`` fields, level-0 pixels): column ``x``, row
#: ``y``, neighbourhood diameter ``size``, orientation ``angle`` in degrees [0, 360), corner
#: score ``response`` and pyramid level ``octave``.
KEYPOINT_DTYPE = np.dtype(
    [
        ("x", "<f4"),
        ("y", "<f4"),
        ("size", "<f4"),
        ("angle", "<f4"),
        ("response", "<f4"),
        ("octave", "u1"),
    ]
)
