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
- :mod:`rio3d.apps`        applications built on the above (the demo)
- :mod:`rio3d.cli`         the ``rio3d`` command line, a thin layer over the above
- :mod:`rio3d.geometry`    rigid transforms, Kabsch, ICP and symmetry-aware rotation errors
- :mod:`rio3d.utils`       atomic files, configs, parallel jobs, timing

Importing it has no side effect; the ``rio3d`` command (and its worker processes) makes
Open3D's import lazy about Open3D-ML (:mod:`rio3d.utils.o3d`).
"""

from rio3d.errors import DatasetError, RioError

__version__ = "0.1.0"

__all__ = ["DatasetError", "RioError", "__version__"]
