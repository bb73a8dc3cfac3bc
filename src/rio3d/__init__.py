"""rio3d: 3D object instance re-localization in changing indoor environments.

The package follows the data as it flows:

- :mod:`rio3d.dataset`     reading and writing the 3RScan format, and its conventions
- :mod:`rio3d.synth`       synthetic changing indoor scenes written in that format
- :mod:`rio3d.volumes`     TSDF volumes, patches and Harris 3D keypoints
- :mod:`rio3d.descriptors` local descriptors (FPFH, SHOT, learned) behind one interface
- :mod:`rio3d.models`      the learned networks and their training
- :mod:`rio3d.pose`        matching, RANSAC and per-object re-localization
- :mod:`rio3d.benchmark`   the evaluator, the metrics and the benchmark runner
- :mod:`rio3d.render`      CPU renderings and plots
- :mod:`rio3d.cli`         the ``rio3d`` command line, a thin layer over the above
- :mod:`rio3d.geometry`    rigid transforms, Kabsch and symmetry-aware rotation errors
"""

from rio3d.errors import DatasetError, RioError
from rio3d.utils.o3d import install_lazy_open3d_ml

install_lazy_open3d_ml()

__version__ = "0.1.0"

__all__ = ["DatasetError", "RioError", "__version__"]
